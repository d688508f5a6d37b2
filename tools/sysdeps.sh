#!/usr/bin/env bash
# System libraries the Python wheels need on bare Debian 12:
#   gmsh's wheel links libGLU/libGL/X11 (no display needed);
#   scikit-sparse (CHOLMOD) builds against libsuitesparse-dev; OpenBLAS makes it ~9x faster.
# Installs what is missing when run as root with apt-get; otherwise says what to install.
set -u
PKGS="libglu1-mesa libgl1 libxrender1 libxcursor1 libxfixes3 libxext6 libxft2 libfontconfig1
libxinerama1 libx11-6 libgomp1 libsuitesparse-dev libopenblas0-pthread"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if ! command -v apt-get >/dev/null 2>&1; then
  echo "sysdeps: not a Debian system; make sure these (or equivalents) are installed:$missing" >&2
  exit 0
fi
SUDO=""
if [ "$(id -u)" != 0 ]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then SUDO="sudo -n"; else
    echo "sysdeps: not root; please install:$missing" >&2; exit 0; fi
fi
echo "sysdeps: installing$missing" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
