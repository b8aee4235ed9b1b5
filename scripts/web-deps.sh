#!/usr/bin/env bash
# npm packages of the dashboard (three.js) and of the browser/API tests, from package-lock.json.
# Idempotent: skips the install when node_modules matches the lock file.
# Then copies the browser modules the dashboard imports into web/vendor/ (git-ignored), so the
# server serves three.js itself and the page needs no download at run time.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f package.json ] || exit 0
stamp=node_modules/.lock-stamp
if ! { [ -f "$stamp" ] && cmp -s package-lock.json "$stamp"; }; then
  npm ci --no-audit --no-fund --loglevel=error >/dev/null
  cp package-lock.json "$stamp"
fi
if [ -d web ] && [ -f node_modules/three/build/three.module.js ]; then
  mkdir -p web/vendor/addons
  for f in three.module.js three.core.js; do
    cmp -s "node_modules/three/build/$f" "web/vendor/$f" || cp "node_modules/three/build/$f" web/vendor/
  done
  src=node_modules/three/examples/jsm/controls/OrbitControls.js
  cmp -s "$src" web/vendor/addons/OrbitControls.js || cp "$src" web/vendor/addons/OrbitControls.js
fi
