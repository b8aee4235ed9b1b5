#!/usr/bin/env bash
# Throughput and latency of GET /api/v1/robot under load (wrk), beside a baseline measured in the
# same run: a minimal Beast server answering the same bytes (tools/http_baseline.cpp).
#   scripts/bench/http-load.sh [seconds] [connections]
set -euo pipefail
cd "$(dirname "$0")/../.."
secs=${1:-10}; conns=${2:-32}
scripts/build.sh youbot_server http_baseline >/dev/null
dir=$(mktemp -d)
build/bin/youbot-server --port 0 --data-dir "$dir" --speed 1 >"$dir/out" 2>"$dir/err" &
srv=$!
trap 'kill $srv $base 2>/dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 100); do grep -q listening "$dir/out" && break; sleep 0.1; done
url=$(head -1 "$dir/out" | awk '{print $3}'); port=$(echo "$url" | sed 's/.*:\([0-9]*\)\/.*/\1/'); token=${url##*token=}
curl -s -H "Authorization: Bearer $token" "http://127.0.0.1:$port/api/v1/robot" >"$dir/body.json"
bport=$((port + 1))
build/bin/http-baseline $bport "$dir/body.json" >/dev/null &
base=$!
sleep 0.5
run() { wrk -t2 -c"$conns" -d"${secs}s" --latency -H "Authorization: Bearer $token" "$1" | tee "$dir/wrk.$2"; }
echo "== baseline (minimal Beast, same bytes)"; run "http://127.0.0.1:$bport/api/v1/robot" base
echo "== youbot-server GET /api/v1/robot";       run "http://127.0.0.1:$port/api/v1/robot" ours
b=$(awk '/Requests\/sec/ {print $2}' "$dir/wrk.base"); o=$(awk '/Requests\/sec/ {print $2}' "$dir/wrk.ours")
echo "requests/s: baseline $b, youbot-server $o, ratio $(python3 -c "print(round($o/$b, 3))")"
