#!/usr/bin/env bash
# Installs Debian's headless-capable `chromium` for the review page's browser
# test (crates/review/tests/browser.rs) when it is missing and apt can; says
# so and goes on when it cannot (the test then skips, saying why).
set -uo pipefail
if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then
    echo "chromium: $(command -v chromium || command -v chromium-browser)"
    exit 0
fi
if command -v apt-get >/dev/null 2>&1 && [[ $(id -u) -eq 0 ]]; then
    if apt-get update -qq >/dev/null 2>&1 &&
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null 2>&1; then
        echo "chromium: installed $(chromium --version 2>/dev/null)"
        exit 0
    fi
fi
echo "skipped: cannot install chromium; the review page's browser test will skip"
exit 0
