#!/usr/bin/env bash
# npm packages of the dashboard (three.js) and of the browser/API tests, from package-lock.json.
# Idempotent: skips the install when node_modules matches the lock file.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f package.json ] || exit 0
stamp=node_modules/.lock-stamp
if [ -f "$stamp" ] && cmp -s package-lock.json "$stamp"; then exit 0; fi
npm ci --no-audit --no-fund --loglevel=error >/dev/null
cp package-lock.json "$stamp"
