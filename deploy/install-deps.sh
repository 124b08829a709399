#!/usr/bin/env bash
# Installs every Debian package qdfleet needs to build, test and run. Idempotent: packages
# already present are skipped, so a second run costs a few seconds.
set -euo pipefail

packages=(
  build-essential cmake pkg-config ninja-build lld clang libclang-rt-dev
  libeigen3-dev libbullet-dev
  liblcm-dev liblcm-bin libglib2.0-dev
  libprotobuf-dev protobuf-compiler
  libboost-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcairo2-dev libpng-dev libssl-dev libnanoflann-dev
  iproute2 util-linux nftables protobuf-compiler
  liblcm-java libjchart2d-java default-jdk-headless xvfb python3-numpy
  pybind11-dev python3-dev python3-pandas
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
