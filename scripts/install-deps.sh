#!/usr/bin/env bash
# Installs, with apt-get, every Debian package that pointcal's build, tests,
# benchmarks and demo need. Idempotent: checks first, and a machine that has
# them all does nothing. Nothing is downloaded at build time.
set -euo pipefail

packages=(
  build-essential cmake pkg-config ccache
  libeigen3-dev libceres-dev libopencv-dev libapriltag-dev libyaml-cpp-dev
  libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev
  liborocos-kdl-dev   # second, independent FK/Jacobian in tests and benchmarks
  liburdfdom-dev libkdl-parser-dev   # robots from URDF; KDL built from the same URDF (tests)
  python3-yaml        # tests: every file pointcal writes reads the same under PyYAML (YAML 1.1)
  visp-images-data    # real AprilTag photograph with reference corners (tests)
  protobuf-compiler libprotobuf-dev   # drivers: ABB EGM messages (egm.proto)
  chromium            # headless screenshot of the HTML report (tests)
  # Optional for the build, used by bench/peers (the peer comparison and its
  # ctest, which skips without them): Octave's lsqnonlin and scipy.
  octave octave-optim python3-scipy
  lld                 # the linker of make build and make test (Makefile)
  clang libclang-rt-14-dev   # `make fuzz`: libFuzzer harnesses with ASan/UBSan
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
