#!/usr/bin/env bash
# Installs the Debian packages the build and the tests need, and nothing when they are all there.
# Idempotent: the `mocap` launcher calls it before every configure; a machine that has everything
# pays one dpkg query.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler
  libeigen3-dev libceres-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-calib3d-dev libopencv-videoio-dev
  libusb-1.0-0-dev
  nlohmann-json3-dev libcli11-dev libyaml-cpp-dev libcliquer-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3
  # The BVH import test runs Blender headless (about 100 MB, two minutes to install).
  blender
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
if [[ $(id -u) -ne 0 ]]; then
  SUDO=sudo
else
  SUDO=
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done" >&2
