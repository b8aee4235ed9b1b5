#!/usr/bin/env bash
# libFuzzer targets of tests/fuzz (docs/fuzzing.md), built with Debian's clang into build-fuzz/.
#   scripts/fuzz.sh build                        configure (once) and build every target
#   scripts/fuzz.sh run TARGET SECONDS [OPT...]  fuzz TARGET for SECONDS from a temporary copy of
#                                                tests/fuzz/corpus/TARGET; OPTs go to libFuzzer
#                                                (e.g. -fork=2); exit non-zero on any finding
#   scripts/fuzz.sh list                         the targets
# Env: FUZZ_BUILD_DIR (build-fuzz), JOBS (nproc), FUZZ_CXX / FUZZ_CC (clang++ / clang),
# ASAN_OPTIONS / UBSAN_OPTIONS (defaults below).
# Findings (crash-*, leak-*, timeout-*, oom-*) are kept in FUZZ_BUILD_DIR/artifacts/TARGET/,
# the whole libFuzzer log in FUZZ_BUILD_DIR/logs/TARGET.log.
set -euo pipefail
cd "$(dirname "$0")/.."
FUZZ_BUILD_DIR=${FUZZ_BUILD_DIR:-build-fuzz}

usage() {
  sed -n '2,10p' "$0" >&2
  exit 2
}

targets() { for f in tests/fuzz/fuzz_*.cpp; do basename "$f" .cpp; done; }

case "${1:-}" in
  build)
    start=$(date +%s)
    if [ ! -f "$FUZZ_BUILD_DIR/build.ninja" ]; then
      mkdir -p "$FUZZ_BUILD_DIR"
      cmake -S . -B "$FUZZ_BUILD_DIR" -G Ninja -DYOUBOT_FUZZ=ON -DCMAKE_BUILD_TYPE=Debug \
        -DCMAKE_CXX_COMPILER="${FUZZ_CXX:-clang++}" -DCMAKE_C_COMPILER="${FUZZ_CC:-clang}" \
        >"$FUZZ_BUILD_DIR/configure.log" 2>&1 || { cat "$FUZZ_BUILD_DIR/configure.log"; exit 1; }
    fi
    ninja -C "$FUZZ_BUILD_DIR" -j "${JOBS:-$(nproc)}"  # all: every youbot_fuzz_target()
    echo "fuzz build: $(( $(date +%s) - start )) s"
    ;;
  run)
    [ $# -ge 3 ] || usage
    target=$2 seconds=$3
    shift 3
    bin=$FUZZ_BUILD_DIR/bin/$target
    seeds=tests/fuzz/corpus/$target
    [ -x "$bin" ] || { echo "fuzz: $bin is missing: run scripts/fuzz.sh build" >&2; exit 1; }
    [ -d "$seeds" ] || { echo "fuzz: no seed corpus $seeds" >&2; exit 1; }
    artifacts=$FUZZ_BUILD_DIR/artifacts/$target
    log=$FUZZ_BUILD_DIR/logs/$target.log
    mkdir -p "$artifacts" "$(dirname "$log")"
    work=$(mktemp -d "${TMPDIR:-/tmp}/fuzz-$target.XXXXXX")
    trap 'rm -rf "$work"' EXIT
    cp -R "$seeds/." "$work/"  # libFuzzer writes new inputs into its first corpus directory
    dict=()
    [ -f "tests/fuzz/$target.dict" ] && dict=("-dict=tests/fuzz/$target.dict")
    # A 64 MB quarantine (ASan's default 256 MB) keeps two fuzzers beside the suites ~150 MB each;
    # leaks are findings; UBSan prints where.
    export ASAN_OPTIONS=${ASAN_OPTIONS:-quarantine_size_mb=64:detect_leaks=1}
    export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
    before=$(ls "$artifacts" | wc -l)
    echo "fuzz: $target for $seconds s from $(ls "$seeds" | wc -l) seeds (log: $log)"
    rc=0
    "$bin" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
      -artifact_prefix="$artifacts/" "${dict[@]}" "$@" "$work" >"$log" 2>&1 || rc=$?
    after=$(ls "$artifacts" | wc -l)
    if [ "$rc" -ne 0 ] || [ "$after" -ne "$before" ]; then
      tail -n 60 "$log"
      echo "fuzz: $target FAILED (libFuzzer exit $rc; findings in $artifacts/:" \
        "$(ls -t "$artifacts" | head -n 3 | tr '\n' ' '))" >&2
      exit 1
    fi
    # The last status line (execs, coverage, corpus) and the final stats.
    grep -E "^#[0-9]+[[:space:]]+DONE" "$log" | tail -n 1 || true
    grep -E '^(Done [0-9]+ runs|stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb))' "$log"
    echo "fuzz: $target: 0 findings"
    ;;
  list) targets ;;
  *) usage ;;
esac
