#!/usr/bin/env bash
# System libraries for headless MuJoCo rendering on the CPU (EGL with Mesa's software driver).
set -euo pipefail

PACKAGES="libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6"

have_libs() {
    ldconfig -p 2>/dev/null | grep -q "libEGL_mesa.so" && ldconfig -p 2>/dev/null | grep -q "libOSMesa.so"
}

if have_libs; then
    exit 0
fi
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing headless rendering libraries: $PACKAGES"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $PACKAGES >/dev/null
    exit 0
fi
cat >&2 <<MSG
cbet-pipeline needs EGL/OSMesa libraries to render MuJoCo cameras headless, and they are missing.
Install them with your system's package manager, for example on Debian/Ubuntu:

    sudo apt-get update && sudo apt-get install -y $PACKAGES

then run the command again.
MSG
exit 1
