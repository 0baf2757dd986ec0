#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# A real Blender binary with a window, for the checks the bpy wheel cannot
# make (a screenshot of Blender's window, the Vulkan backend, Python 3.13):
# Debian trixie's Blender 4.3.2 in a chroot, with Xvfb, Mesa's llvmpipe
# (OpenGL) and lavapipe (Vulkan), and this tree bind-mounted at the same path.
# Needs root and Debian's package mirror; about 2 minutes and 1.5 GB.
#
#   sudo tools/blender_chroot.sh [DIR]          # default /tmp/trixie
#   sudo chroot /tmp/trixie sh -c 'Xvfb :99 -screen 0 1920x1080x24 & sleep 2; cd /work/main &&
#     DISPLAY=:99 blender --factory-startup --python tools/ui_screenshot.py -- --out docs/ui.png'
#
# See docs/dev/compatibility.md (Vulkan, Python 3.13) for what it measured.
set -eu
DIR=${1:-/tmp/trixie}
TREE=$(cd "$(dirname "$0")/.." && pwd)
[ "$(id -u)" = 0 ] || { echo "blender_chroot.sh: needs root (debootstrap, chroot, mount)" >&2; exit 2; }
command -v debootstrap >/dev/null || apt-get install -y debootstrap
[ -x "$DIR/usr/bin/apt-get" ] || debootstrap --variant=minbase trixie "$DIR" http://deb.debian.org/debian
mountpoint -q "$DIR/proc" || mount -t proc proc "$DIR/proc"
mountpoint -q "$DIR/dev" || mount --bind /dev "$DIR/dev"
mkdir -p "$DIR$TREE"
mountpoint -q "$DIR$TREE" || mount --bind "$TREE" "$DIR$TREE"
cp /etc/resolv.conf "$DIR/etc/"
chroot "$DIR" sh -c 'apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
  blender xvfb xauth x11-apps mesa-utils libgl1-mesa-dri mesa-vulkan-drivers python3-numpy python3-pip'
# OpenImageIO for the bakes' every pass: the extension's own cp313 wheel (./sdf build fetches it into .whl/)
WHEEL=$(ls "$TREE"/.whl/openimageio-*-cp313-cp313-manylinux*_x86_64.whl 2>/dev/null | head -1 || true)
if [ -n "$WHEEL" ]; then
  chroot "$DIR" pip3 install --quiet --break-system-packages --no-deps "$WHEEL"
else
  echo "blender_chroot.sh: no cp313 OpenImageIO wheel in .whl/ (run ./sdf build first); bakes will write RGBA only" >&2
fi
chroot "$DIR" blender --version | head -1
