#!/usr/bin/env bash
# Debian libraries the Panda3D viewer loads for offscreen rendering (software tinydisplay
# needs libX11; headless EGL/GL needs libEGL, libGL and Mesa's drivers). Installs only what
# is missing, and only where apt-get and root are available; prints what it did.
set -euo pipefail
need=()
have() { ldconfig -p 2>/dev/null | grep -q "$1"; }
have 'libX11.so.6' || need+=(libx11-6)
have 'libGL.so.1' || need+=(libgl1)
have 'libEGL.so.1' || need+=(libegl1)
[ -e /usr/lib/x86_64-linux-gnu/dri ] || [ -e /usr/lib/aarch64-linux-gnu/dri ] || need+=(libgl1-mesa-dri)
[ ${#need[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -ne 0 ] || ! command -v apt-get >/dev/null 2>&1; then
  echo "warning: missing system libraries for offscreen rendering: ${need[*]}" >&2
  echo "warning: install them with: sudo apt-get install ${need[*]}" >&2
  exit 0
fi
echo "installing system libraries for offscreen rendering: ${need[*]}"
apt-get update -qq
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
