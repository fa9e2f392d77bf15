#!/usr/bin/env bash
# Installs the Debian packages the build, tests and notebooks need, only when
# missing. Idempotent; run as root on Debian bookworm.
set -euo pipefail
PACKAGES=(
  build-essential cmake g++ clang libclang-rt-14-dev
  libceres-dev libsuitesparse-dev libeigen3-dev libfmt-dev libopencv-dev
  libcli11-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev libboost-math-dev libssl-dev
  liborocos-kdl-dev
  chromium
  python3 python3-numpy python3-scipy python3-sympy python3-matplotlib
  python3-nbconvert python3-ipykernel jupyter-nbconvert
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all ${#PACKAGES[@]} packages present" >&2
  exit 0
fi
echo "deps: installing ${missing[*]}" >&2
if [ "$(id -u)" -ne 0 ]; then
  echo "deps: must run as root to install packages" >&2
  exit 2
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
