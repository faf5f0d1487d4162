#!/bin/sh
# Installs the Debian/Ubuntu packages cumulo needs on a machine without a GPU driver: Mesa's
# software Vulkan (lavapipe) and GL (llvmpipe). With --test, also a virtual X display and the X11
# libraries the viewer's test loads, and Chromium for the browser page's test (docs/WEB.md). Packages already installed are skipped; as root it runs
# apt-get itself, as a user through sudo.
set -eu
packages="mesa-vulkan-drivers libegl1 libgl1-mesa-dri"
if [ "${1:-}" = "--test" ]; then
  packages="$packages xvfb xauth libx11-xcb1 libxcursor1 libxi6 libxrandr2 libxkbcommon-x11-0 chromium"
fi
need=""
for package in $packages; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || need="$need $package"
done
[ -n "$need" ] || exit 0
if [ "$(id -u)" -eq 0 ]; then
  as_root=""
elif command -v sudo >/dev/null 2>&1; then
  as_root="sudo"
else
  echo "system-packages.sh: installing$need needs root, and there is no sudo: run it as root" >&2
  exit 1
fi
$as_root apt-get update -qq
DEBIAN_FRONTEND=noninteractive $as_root apt-get install -y -qq $need >/dev/null
