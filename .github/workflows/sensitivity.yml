# Sensitivity report on every pull request: build dhis, reproduce the paper's studies, compare
# them with the baseline stored in the repository, check the paper's claims against the
# expected verdicts, publish report.html and the JUnit results, and write the step summary.
# The steps are ci/sensitivity-report.sh, which this project's own CI (.ci/run) runs too.
name: sensitivity report

on:
  pull_request:
  push:
    branches: [main]

permissions:
  contents: read

jobs:
  report:
    runs-on: ubuntu-latest
    timeout-minutes: 30
    steps:
      - uses: actions/checkout@v4
      - name: Build dhis
        run: cargo build --release --locked -p dhis-cli
      - name: Reproduce, compare with the baseline, check the claims
        run: bash ci/sensitivity-report.sh target/release/dhis data/baseline sensitivity
      - name: Publish the report
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: sensitivity-report
          path: |
            sensitivity/report/
            sensitivity/compare.md
            sensitivity/claims.md
            sensitivity/*.xml
      - name: Publish the test results
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: junit
          path: sensitivity/*.xml
