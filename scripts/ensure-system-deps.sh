#!/usr/bin/env bash
# Debian packages the stack needs: EGL + Mesa for MuJoCo's offscreen CPU rendering, and Chromium
# for the report's browser test (tests/test_html_report.py). Installs only what is missing
# (needs root, as on CI and the development machines).
set -euo pipefail
missing=()
ldconfig -p | grep -q 'libEGL.so.1' || missing+=(libegl1)
ldconfig -p | grep -q 'libGL.so.1' || missing+=(libgl1 libgl1-mesa-dri)
command -v chromium >/dev/null || missing+=(chromium)
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
  echo "error: missing Debian packages: ${missing[*]} (install them; needs root)" >&2
  exit 1
fi
apt-get update -qq
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
