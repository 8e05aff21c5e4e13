#!/usr/bin/env bash
# Installs the firmware toolchain from Debian's packages if it is missing:
# avr-gcc and avr-libc (the firmware), simavr and libsimavr-dev (the simulated
# board). Uses sudo when not root. Exits 0 if everything is there afterwards,
# 1 if it could not be installed (no apt, no network, no permission).
set -uo pipefail

packages=(gcc-avr avr-libc simavr libsimavr-dev)
missing=()
for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
    echo "toolchain: all of ${packages[*]} installed"
    exit 0
fi
if ! command -v apt-get >/dev/null; then
    echo "toolchain: missing ${missing[*]} and there is no apt-get to install them"
    exit 1
fi
sudo=()
if [ "$(id -u)" -ne 0 ]; then
    if ! command -v sudo >/dev/null; then
        echo "toolchain: missing ${missing[*]}; not root and no sudo"
        exit 1
    fi
    sudo=(sudo)
fi
echo "toolchain: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
if ! "${sudo[@]}" apt-get update -qq || ! "${sudo[@]}" apt-get install -y -qq "${missing[@]}"; then
    echo "toolchain: apt-get could not install ${missing[*]}"
    exit 1
fi
