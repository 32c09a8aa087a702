#!/usr/bin/env bash
# Install Debian's Chromium (and the fonts it renders with) for the browser test
# tests/test_browser.py, non-interactively, on a fresh Debian machine (run as root).
# Idempotent: does nothing when /usr/bin/chromium already runs.
set -euo pipefail

if [ -x /usr/bin/chromium ] && /usr/bin/chromium --version >/dev/null 2>&1; then
    echo "install_browser: $(/usr/bin/chromium --version) already installed"
    exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# chromium: the browser (its package brings SwiftShader, the CPU WebGL renderer the test uses);
# fonts-liberation: a font so pages do not render with missing glyphs.
$SUDO apt-get install -y -qq --no-install-recommends chromium fonts-liberation ca-certificates
echo "install_browser: $(/usr/bin/chromium --version) installed"
