#!/bin/sh
# Runs the scenario suite (tests/server/scenarios/task_scenario_test.cpp; its DISABLED_ ones too
# with ALSO_DISABLED=1) on several seeds, one simulation at a time, and prints a Markdown table:
# scenario × seed → pass / fail code@step, wall seconds, and each scenario's success as k of N
# seeds. Judged as the tests judge: the task succeeded and the simulation's ground truth has the
# object at rest (upright if it was) on the release surface. Exits 1 when a scenario succeeds on
# fewer than NEED percent of its seeds (default 90: 9 of 10). Run before every resolve:
#   JOBS=2 scripts/bench/scenarios.sh build "$(seq -s ' ' 1 10)"
# usage: [JOBS=n] [NEED=pct] scripts/bench/scenarios.sh [BUILD_DIR] [SEEDS] [GTEST_FILTER]
#   e.g. scripts/bench/scenarios.sh build "1 2 3" 'TaskScenario.*U*'
# The seeds are consecutive from 1, never picked: a scenario's CI seed is one of them.
# The raw lines ([scenario] ...) are kept in $BUILD_DIR/scenarios.log, each seed's whole test
# output in $BUILD_DIR/scenarios-seedN.out.
set -u
build=${1:-build}
seeds=${2:-1 2 3}
filter=${3:-'TaskScenario.*:-TaskScenario.InvisibleObjectColourFailsWithObjectNotFound:TaskScenario.CancelBringsTheRobotToRest'}
jobs=${JOBS:-1}
need=${NEED:-90}
log="$build/scenarios.log"
: >"$log"
running=0
for seed in $seeds; do
  (YOUBOT_SCENARIO_SEED=$seed "$build/tests/server_tests" --gtest_filter="$filter" \
    ${ALSO_DISABLED:+--gtest_also_run_disabled_tests} >"$build/scenarios-seed$seed.out" 2>&1
   grep '^\[scenario\]' "$build/scenarios-seed$seed.out" | tee -a "$log") &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then wait; running=0; fi
done
wait
python3 - "$log" "$need" <<'PY'
import re, sys
runs, seeds, names = {}, [], []
for line in open(sys.argv[1]):
    f = dict(re.findall(r'(\w+)=(\S+)', line.split(' (')[0]))
    name, seed = line.split()[1], int(f['seed'])
    if name not in names: names.append(name)
    if seed not in seeds: seeds.append(seed)
    cell = 'pass' if f['result'] == 'pass' else f['code'] + \
        ('' if f['truth'] == 'off' else ' (truth: on)')
    if f['result'] != 'pass' and f['status'] == 'succeeded':
        why = next((w for w in ('in the gripper', 'not at rest', 'outside the top outline',
                                'not resting on the top') if w in line), 'off')
        cell = 'succeeded, truth: ' + why
    runs[name, seed] = '%s, %.0f s' % (cell, float(f['wall_s']))
seeds.sort()
need = float(sys.argv[2])
print('| Scenario | k of N | ' + ' | '.join('seed %d' % s for s in seeds) + ' |')
print('|---|---|' + '---|' * len(seeds))
short = []
for n in names:
    cells = [runs[n, s] for s in seeds if (n, s) in runs]
    k = sum(c.startswith('pass') for c in cells)
    if 100.0 * k < need * len(cells): short.append('%s: %d of %d' % (n, k, len(cells)))
    print('| %s | %d of %d | ' % (n, k, len(cells)) +
          ' | '.join(runs.get((n, s), '–') for s in seeds) + ' |')
ok = sum(v.startswith('pass') for v in runs.values())
print('\npassed %d / %d runs' % (ok, len(runs)))
if short:
    print('below %g %%: ' % need + '; '.join(short))
    sys.exit(1)
PY
