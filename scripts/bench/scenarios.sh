#!/bin/sh
# Runs the scenario suite (tests/server/scenarios/task_scenario_test.cpp, disabled tests
# included) on several seeds, one simulation at a time, and prints a Markdown table:
# scenario × seed → pass / fail code@step, wall seconds. Judged as the tests judge: the task
# succeeded and the simulation's ground truth has the object at rest on the release surface.
# usage: scripts/bench/scenarios.sh [BUILD_DIR] [SEEDS] [GTEST_FILTER]
#   e.g. scripts/bench/scenarios.sh build "1 2 3" 'TaskScenario.*U*'
# The raw lines ([scenario] ...) are kept in $BUILD_DIR/scenarios.log, each seed's whole test
# output in $BUILD_DIR/scenarios-seedN.out.
set -u
build=${1:-build}
seeds=${2:-1 2 3}
filter=${3:-'TaskScenario.*:-TaskScenario.InvisibleObjectColourFailsWithObjectNotFound:TaskScenario.CancelBringsTheRobotToRest'}
log="$build/scenarios.log"
: >"$log"
for seed in $seeds; do
  YOUBOT_SCENARIO_SEED=$seed "$build/tests/server_tests" --gtest_filter="$filter" \
    --gtest_also_run_disabled_tests >"$build/scenarios-seed$seed.out" 2>&1
  grep '^\[scenario\]' "$build/scenarios-seed$seed.out" | tee -a "$log"
done
python3 - "$log" <<'PY'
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
print('| Scenario | ' + ' | '.join('seed %d' % s for s in seeds) + ' |')
print('|---|' + '---|' * len(seeds))
for n in names:
    print('| %s | ' % n + ' | '.join(runs.get((n, s), '–') for s in seeds) + ' |')
ok = sum(v.startswith('pass') for v in runs.values())
print('\npassed %d / %d runs' % (ok, len(runs)))
PY
