#!/usr/bin/env bash
# Install Debian's chromium for the browser test (tests/test_browser.py), if it is missing.
#
#     bash tools/install_chromium.sh
#
# Idempotent: does nothing when /usr/bin/chromium exists. Needs root (CI runs as root) or
# sudo. Playwright drives this system browser; `playwright install` is never run (it would
# download its own browser, which this machine cannot reach). RECIPES: about 40 s.
set -euo pipefail

CHROMIUM=/usr/bin/chromium

if [[ -x "$CHROMIUM" ]]; then
    echo "install_chromium: $CHROMIUM is already installed: $("$CHROMIUM" --version 2>/dev/null || true)"
    exit 0
fi

if [[ "$(id -u)" -eq 0 ]]; then
    SUDO=()
elif command -v sudo >/dev/null 2>&1; then
    SUDO=(sudo)
else
    echo "install_chromium: $CHROMIUM is missing and this is not root (and there is no sudo)" >&2
    exit 1
fi

echo "install_chromium: $CHROMIUM is missing; running:" \
    "${SUDO[*]:+${SUDO[*]} }apt-get update && ${SUDO[*]:+${SUDO[*]} }apt-get install -y chromium"
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update
"${SUDO[@]}" apt-get install -y chromium

if [[ ! -x "$CHROMIUM" ]]; then
    echo "install_chromium: apt-get finished but $CHROMIUM is still missing" >&2
    exit 1
fi
echo "install_chromium: installed $("$CHROMIUM" --version 2>/dev/null || echo "$CHROMIUM")"
