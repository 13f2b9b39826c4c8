#!/usr/bin/env bash
# Installs cranelab's build, test and plotting dependencies from Debian 12's archive.
# Skips apt entirely when everything is already there, so repeated `make` calls are quick.
set -euo pipefail

packages=(
  build-essential cmake
  libeigen3-dev libsundials-dev libtomlplusplus-dev libcli11-dev libfmt-dev
  libgtest-dev libbenchmark-dev
  python3-numpy python3-scipy python3-matplotlib
  pybind11-dev python3-pybind11 python3-pytest python3-dask python3-distributed
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
