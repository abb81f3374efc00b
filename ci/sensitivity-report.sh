#!/usr/bin/env bash
# The CI steps of a sensitivity-report pipeline, shared by the GitHub Actions workflow
# (.github/workflows/sensitivity.yml), the GitLab CI job (.gitlab-ci.yml) and this project's own
# CI (.ci/run), so the examples cannot rot: reproduce the paper's studies, draw the report,
# compare with the stored baseline, check the paper's claims against the expected verdicts,
# write a Markdown summary (to $GITHUB_STEP_SUMMARY when it is set), and fail when anything
# moved beyond tolerance or a verdict changed.
#
# usage: ci/sensitivity-report.sh DHIS BASELINE_DIR OUT_DIR
set -euo pipefail
dhis="$1"
baseline="$2"
out="$3"
mkdir -p "$out"
summary="${GITHUB_STEP_SUMMARY:-$out/summary.md}"

"$dhis" --version
"$dhis" reproduce --out "$out/results" --quiet
"$dhis" report "$out/results" --out "$out/report"

# dhis compare: 0 nothing moved, 1 something did, 2 the two cannot be compared.
compare=0
"$dhis" compare "$baseline" "$out/results" --metric-rtol 1e-5 --format md --out "$out/compare.md" >/dev/null || compare=$?
"$dhis" compare "$baseline" "$out/results" --metric-rtol 1e-5 --format junit --out "$out/compare.xml" >/dev/null || true

# check-claims --expect: 0 while every verdict is the expected one, 1 when any changed.
claims=0
"$dhis" check-claims "$out/results" --expect docs/expected-claims.toml --format md --out "$out/claims.md" >/dev/null || claims=$?
"$dhis" check-claims "$out/results" --expect docs/expected-claims.toml --format junit --out "$out/claims.xml" >/dev/null || true

{
    cat "$out/compare.md"
    echo
    echo "## The paper's claims"
    echo
    cat "$out/claims.md"
} >>"$summary"

echo "sensitivity report: compare exit $compare, check-claims exit $claims; report in $out/report, summary in $summary"
if [ "$compare" -ne 0 ] || [ "$claims" -ne 0 ]; then
    exit 1
fi
