#!/usr/bin/env bash
# Installs the Debian 12 packages fibreflow needs to build, test, benchmark
# and draw its figures. Run as root (or through sudo).
set -euo pipefail
packages=(
  build-essential cmake ninja-build git
  libeigen3-dev libboost-dev libfmt-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev libsundials-dev
  libgtest-dev libbenchmark-dev clang libclang-rt-14-dev
  librandom123-dev libopenmpi-dev openmpi-bin
  python3 python3-matplotlib python3-numpy python3-scipy
  pybind11-dev python3-dev python3-pytest python3-pandas
)
missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" ||
    missing+=("$package")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
