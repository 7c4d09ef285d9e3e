#!/usr/bin/env bash
# Debian packages the stack needs at run time: EGL + Mesa for MuJoCo's offscreen CPU rendering.
# Installs them only when missing (needs root, as on CI and the development machines).
set -euo pipefail
if ldconfig -p | grep -q 'libEGL.so.1' && ldconfig -p | grep -q 'libGL.so.1'; then
  exit 0
fi
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
  echo "error: libEGL/libGL missing; install Debian's libegl1 libgl1 libgl1-mesa-dri (needs root)" >&2
  exit 1
fi
apt-get update -qq
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl1 libgl1 libgl1-mesa-dri >/dev/null
