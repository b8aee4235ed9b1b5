#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine (packages), builds, and starts youbot-server on the simulated
# robot. Extra arguments go to the server, e.g. scripts/run-server.sh --port 9000 --speed 2
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/web-deps.sh
scripts/build.sh youbot_server >/dev/null
exec build/bin/youbot-server --backend sim "$@"
