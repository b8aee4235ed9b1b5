#!/bin/sh
# The compose test without containers (ctest api_suite_shared_server): one youbot-server on the
# simulation at --speed 0 and the headless API suite run against it file after file, exactly as
# docker/api-tests.sh does in the api-tests container, so a test file that leaves the shared
# server changed for the next one fails here, in CI, and not only in Docker.
#   docker/api-tests-shared.sh path/to/youbot-server
set -u
cd "$(dirname "$0")/.."
bin=${1:?usage: docker/api-tests-shared.sh path/to/youbot-server}
dir=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; rm -rf "$dir"' EXIT
op=shared-operator-token-$$
viewer=shared-viewer-token-$$
"$bin" --port 0 --speed 0 --seed 1 --token "$op" --viewer-token "$viewer" --data-dir "$dir" \
  >"$dir/out" 2>/dev/null &
pid=$!
i=0
until grep -q '^listening on ' "$dir/out" 2>/dev/null; do
  i=$((i + 1))
  if [ "$i" -gt 600 ] || ! kill -0 "$pid" 2>/dev/null; then echo "server did not start" >&2; exit 1; fi
  sleep 0.1
done
url=$(sed -n 's#^listening on \(http://[^/]*\)/.*#\1#p' "$dir/out" | head -1)
YOUBOT_URL=$url YOUBOT_TOKEN=$op YOUBOT_VIEWER_TOKEN=$viewer sh docker/api-tests.sh
