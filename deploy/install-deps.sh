#!/usr/bin/env bash
# Installs what wla3 needs from Debian 12's apt, and only what is missing (idempotent).
#   deploy/install-deps.sh           build + test + run dependencies
#   deploy/install-deps.sh --bench   also the benchmark yardsticks (OpenMPI, PyTorch)
#   deploy/install-deps.sh --fuzz    also clang-14 with libFuzzer (tests/fuzz)
#   deploy/install-deps.sh --container  also podman and mmdebstrap (deploy/container)
# Every package is justified in docs/dependencies.md.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools cyclonedds-dev cyclonedds-tools
  libeigen3-dev libceres-dev libopencv-dev
  libmujoco-dev libosmesa6-dev libqhull-dev
  libhdf5-dev libsqlite3-dev sqlite3 libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox iproute2 nftables procps faketime slurm-wlm munge
  openssl libssl-dev libtinyxml2-dev
  libcpp-httplib-dev chromium python3-prometheus-client
)
if [[ "${1:-}" == "--bench" ]]; then
  packages+=(openmpi-bin libopenmpi-dev python3-torch python3-numpy python3-h5py iproute2)
fi
if [[ "${1:-}" == "--fuzz" ]]; then
  packages+=(clang-14 libclang-rt-14-dev libomp-14-dev)
fi
if [[ "${1:-}" == "--container" ]]; then
  packages+=(podman mmdebstrap runc containernetworking-plugins)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [[ ${#missing[@]} -eq 0 ]]; then
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
