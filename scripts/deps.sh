#!/usr/bin/env bash
# The one list of Debian 12 packages this project needs, and the one place that installs them.
# Used by the README's commands, .ci/run and docker/Dockerfile. Idempotent: quiet when all is there.
#   scripts/deps.sh            build + test + run dependencies
#   scripts/deps.sh --runtime  only what the built server needs at run time (docker runtime stage)
#   scripts/deps.sh --print    print the list and exit
set -euo pipefail

BUILD_PKGS=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libboost-dev                  # Beast, Asio (header-only in 1.74)
  libeigen3-dev libexpected-dev nlohmann-json3-dev
  libpcl-dev libopencv-dev      # perception: k-d trees, normals, ICP, hulls; colour spaces, codecs
  libsimbody-dev libfcl-dev     # simulation: articulated dynamics; contact between primitive shapes
  liborocos-kdl-dev             # benchmark baseline: numerical IK
  libsqlite3-dev sqlite3        # persistence
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev      # scripts/fuzz.sh: libFuzzer + ASan/UBSan runtimes (clang 14)
  libroscpp-dev python3-rosmaster ros-message-generation # --backend ros (ROS 1 from Debian)
  libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev
  chromium                      # dashboard tests: playwright-core drives Debian's chromium
  curl wrk procps
)
RUNTIME_PKGS=(                 # the shared libraries of build/bin/youbot-server (ldd), not -dev
  libpcl-common1.13 libpcl-kdtree1.13 libpcl-octree1.13 libpcl-search1.13 libpcl-filters1.13
  libpcl-sample-consensus1.13 libpcl-features1.13 libpcl-segmentation1.13 libpcl-surface1.13
  libpcl-registration1.13 libpcl-io1.13  # io: cloud.pcd / .ply
  libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406
  libsimbody3.7 libfcl0.7 libsqlite3-0
  libroscpp4d                   # --backend ros; pulls rosconsole, rostime, xmlrpcpp, Boost libs
  ca-certificates curl          # curl: the image's HEALTHCHECK
)

pkgs=("${BUILD_PKGS[@]}")
case "${1:-}" in
  --runtime) pkgs=("${RUNTIME_PKGS[@]}") ;;
  --print) printf '%s\n' "${BUILD_PKGS[@]}"; exit 0 ;;
  "") ;;
  *) echo "usage: $0 [--runtime|--print]" >&2; exit 2 ;;
esac

missing=()
# Node.js + npm: any install will do (this machine's comes with npm bundled); Debian's otherwise.
if [ "${1:-}" != "--runtime" ] && ! command -v npm >/dev/null 2>&1; then missing+=(nodejs npm); fi
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "deps: installing ${#missing[@]} Debian packages: ${missing[*]}" >&2
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
