#!/usr/bin/env bash
# Browser check of `dhis report`'s report.html in Debian's headless Chromium (see check_report.mjs).
# Installs what it needs on a fresh machine: Debian's chromium through apt (as root), and the pinned
# npm packages of package-lock.json (playwright-core, pngjs; no browser download).
#
# usage: tests/browser/run.sh REPORT_HTML SCREENSHOT_PNG
# exit: 0 ok; 1 a check failed; 2 usage, install or launch error.
set -euo pipefail

if [ "$#" -ne 2 ]; then
    echo "usage: $0 REPORT_HTML SCREENSHOT_PNG" >&2
    exit 2
fi
here="$(cd "$(dirname "$0")" && pwd)"

if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
    echo "run.sh: node and npm are needed (Node.js >= 20)" >&2
    exit 2
fi

if [ ! -x /usr/bin/chromium ]; then
    log=$(mktemp)
    export DEBIAN_FRONTEND=noninteractive
    apt_install() { apt-get install -y -q --no-install-recommends chromium >>"$log" 2>&1; }
    # A fresh machine may have no package lists yet, or stale ones: update and try again.
    if ! apt_install && ! { apt-get update -q >>"$log" 2>&1 && apt_install; }; then
        cat "$log" >&2
        echo "run.sh: apt-get install chromium failed" >&2
        rm -f "$log"
        exit 2
    fi
    rm -f "$log"
    echo "run.sh: installed $(/usr/bin/chromium --version 2>/dev/null)"
fi

if [ ! -d "$here/node_modules/playwright-core" ] || [ ! -d "$here/node_modules/pngjs" ]; then
    (cd "$here" && npm ci --no-audit --no-fund --loglevel=error) || {
        echo "run.sh: npm ci failed in $here" >&2
        exit 2
    }
fi

exec node "$here/check_report.mjs" "$1" "$2"
