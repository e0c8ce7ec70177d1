#!/usr/bin/env bash
# Installs every Debian package dlvins needs to configure, build, test, benchmark and plot, on a
# Debian 12 machine that has none of them. Idempotent: packages already present are skipped, and
# `apt-get update` runs at most once.
#   scripts/install-deps.sh                 what `make demo`, `make test` and `make bench` need
#   scripts/install-deps.sh --fresh-check   also what scripts/fresh-machine-check.sh needs
#   scripts/install-deps.sh --fixtures      also PyTorch and ONNX for Python, to re-make the parity
#                                           fixtures in tests/data from official implementations
#                                           (tools/fixtures/*.py; never needed to build or test)
# Packages are installed without their "recommends", so every package a step needs is named here.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config git make
  libeigen3-dev
  libceres-dev
  libopencv-dev
  libyaml-cpp-dev
  libcli11-dev
  libspdlog-dev libfmt-dev
  nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libsqlite3-dev
  # ROS bags without ROS: Debian's ROS 1 bag library and message types (rosbag1), the codecs of
  # ROS 1 chunks and MCAP chunks (rosbag2)
  librosbag-storage-dev libsensor-msgs-dev libroslz4-dev liblz4-dev libzstd-dev libbz2-dev
  # zlib: the CRC-32 of MCAP chunks and summaries (rosbag2)
  zlib1g-dev
  # libdeflate: inflating 8-bit grey PNGs (io/png_decoder.cpp), about twice as fast as libpng's zlib
  libdeflate-dev
  libjemalloc2 libjemalloc-dev
  python3 python3-matplotlib python3-numpy
  libtorch-dev
  # oneDNN's own API; its CMake config hard-requires the OpenCL headers and loader, which
  # libdnnl-dev only recommends (without them the build goes on, without oneDNN).
  libdnnl-dev ocl-icd-opencl-dev
  # /usr/bin/time for `make bench`
  time
  # `dlvins bench sweep --engine slurm`'s test starts a throw-away one-node cluster on localhost
  # (tests/support/slurm_cluster): the controller, the node daemon, sbatch/squeue/sacct/scancel and
  # munge's authentication daemon (not the slurm-wlm metapackage, which pulls docs and extras).
  # Their init scripts are not started where policy-rc.d forbids it or no init system runs (a
  # container, a chroot); under systemd slurmctld/slurmd stay inactive without /etc/slurm/slurm.conf
  # (their units' condition) and munge starts with the key its package made (the test uses its own).
  slurmctld slurmd slurm-client munge
)

for arg in "$@"; do
  case "$arg" in
    --fresh-check) PACKAGES+=(debootstrap git) ;;
    --fixtures) PACKAGES+=(python3-torch python3-onnx) ;;
    -h | --help) sed -n 2,10p "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "install-deps: unknown option '$arg' (see --help)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
