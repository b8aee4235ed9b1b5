#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine (packages, npm), builds once, and runs every test:
# the C++ suites through ctest (unit + integration, including the server through real sockets and
# the browser tests through Debian's chromium), reusing the one build.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/web-deps.sh
start=$(date +%s)
scripts/build.sh
echo "build: $(( $(date +%s) - start )) s"
scripts/fuzz.sh build  # the libFuzzer targets (clang, build-fuzz/); ctest label fuzz runs them
ctest --test-dir "${BUILD_DIR:-build}" --output-on-failure -j "${JOBS:-2}" --timeout 900 "$@"
