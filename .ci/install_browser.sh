#!/usr/bin/env bash
# Install what tests/test_browser.py needs from Debian, non-interactively, on a fresh machine:
#   chromium          the browser, at /usr/bin/chromium (it brings SwiftShader, the CPU WebGL
#                     renderer the headless test draws with: no GPU is needed);
#   fonts-liberation  a font for the viewer's controls;
#   ca-certificates   kept current for apt itself.
# The Python side (playwright, which drives this chromium; no browser download) comes from
# the project's test extra. Idempotent: installs only what is missing. Run as root (or with sudo).
set -euo pipefail

PACKAGES=(chromium fonts-liberation ca-certificates)

missing=()
for pkg in "${PACKAGES[@]}"; do
    if [ "$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null)" != "install ok installed" ]; then
        missing+=("$pkg")
    fi
done

if [ "${#missing[@]}" -gt 0 ]; then
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then
        SUDO="sudo"
    fi
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

/usr/bin/chromium --version
