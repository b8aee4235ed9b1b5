#!/bin/sh
# Runs the headless pick-and-place task on one scene over several seeds and prints one line per
# seed (status, error code, simulated and wall seconds) and the success count.
# usage: scripts/task_batch.sh BUILD_DIR [SCENE.json|demo] [SEEDS] [OBJECT:RELEASE]
set -u
build=${1:-build}
scene=${2:-demo}
seeds=${3:-10}
spec=${4:-green:blue}
ok=0
for seed in $(seq 1 "$seeds"); do
  dir=$(mktemp -d)
  if [ "$scene" = demo ]; then scene_arg=""; else scene_arg="--scene $scene"; fi
  start=$(date +%s.%N)
  # shellcheck disable=SC2086
  "$build/bin/youbot-server" --port 0 --speed 0 --seed "$seed" --token batch-token-1 \
    --data-dir "$dir" $scene_arg --run-task "$spec" >"$dir/out" 2>/dev/null
  rc=$?
  end=$(date +%s.%N)
  line=$(tail -n 1 "$dir/out" | python3 -c 'import json,sys
t=json.loads(sys.stdin.read())
e=t.get("error") or {}
print(t["status"], e.get("code","-"), "step", t["step"], "sim_s %.1f" % t["result"].get("duration",0))' 2>/dev/null)
  echo "seed $seed rc $rc $line wall_s $(echo "$end - $start" | bc)"
  [ "$rc" -eq 0 ] && ok=$((ok + 1))
  rm -rf "$dir"
done
echo "succeeded $ok / $seeds"
