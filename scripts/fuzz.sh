#!/usr/bin/env bash
# Fuzzing campaign: runs every fuzz target (fuzz/fuzz_targets) for
# SECONDS each (default 60; CI runs 20; `scripts/fuzz.sh 3600` is the long
# campaign, whose counts docs/fuzzing.md records) with cargo-fuzz on the
# stable toolchain (`-s none`: libFuzzer with coverage, no sanitizer; optimised, with debug
# assertions and overflow checks). Starts from the seed
# corpus fuzz/corpus/TARGET plus fuzz/regressions/TARGET; new inputs go to a
# scratch corpus, not the repository. Prints executions per target; exits
# non-zero if any target crashes (the input is saved under
# fuzz/artifacts/TARGET/: fix the bug, then move it to fuzz/regressions/TARGET
# so tests/fuzz_corpus.rs replays it on every test run). The summary line
# gives libFuzzer's final coverage: cov (edges) and ft (features).
# FRAGTEX_FUZZ_RUNS=N stops each target after N executions instead (still
# within SECONDS): how the long campaign's 10^7 was shown in less than six
# CPU-hours (docs/fuzzing.md). FRAGTEX_FUZZ_NO_TRACE lists the targets built
# without compare tracing (default `filter`; empty: none, one instrumented
# build for all, as scripts/test.sh's short campaign does).
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(packed filter filter_extreme svg image usd)

command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --version 0.13.2 --locked --quiet
# instrumented builds in their own target dir (FUZZ_TARGET_DIR overrides)
export CARGO_TARGET_DIR=${FUZZ_TARGET_DIR:-${CARGO_TARGET_DIR:-$PWD/target}/fuzz}
(cd fuzz && cargo fuzz build -s none)
# `filter` is built without compare tracing (libFuzzer's hints for
# matching the constants an input is compared with), in a target dir of
# its own since the flags differ: its input is numbers, not magic bytes,
# and on a grown corpus the tracing took 2/3 of its time for the same
# coverage (2.8x the executions without; docs/fuzzing.md). That second
# build rebuilds every dependency (~4.5 min on 2 cores), which a 20 s
# campaign does not repay.
read -r -a no_trace <<<"${FRAGTEX_FUZZ_NO_TRACE-filter}"
no_trace_dir=$CARGO_TARGET_DIR/no-trace-compares
untraced() { [[ ${#no_trace[@]} -gt 0 && " ${no_trace[*]} " == *" $1 "* ]]; }
for t in "${targets[@]}"; do
  if untraced "$t"; then
    (cd fuzz && CARGO_TARGET_DIR=$no_trace_dir cargo fuzz build -s none --no-trace-compares "$t")
  fi
done

scratch=$(mktemp -d "${TMPDIR:-/tmp}/fragtex-fuzz.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
status=0
for t in "${targets[@]}"; do
  mkdir -p "$scratch/$t" "fuzz/artifacts/$t"
  log="$scratch/$t.log"
  set +e
  t0=$SECONDS
  flags=(-s none)
  dir=$CARGO_TARGET_DIR
  if untraced "$t"; then
    flags+=(--no-trace-compares)
    dir=$no_trace_dir
  fi
  (cd fuzz && CARGO_TARGET_DIR=$dir cargo fuzz run "${flags[@]}" "$t" "$scratch/$t" "corpus/$t" "regressions/$t" -- \
      -max_total_time="$secs" ${FRAGTEX_FUZZ_RUNS:+-runs="$FRAGTEX_FUZZ_RUNS"} -timeout=10 -rss_limit_mb=3072 -max_len=65536 \
      -artifact_prefix="artifacts/$t/" -print_final_stats=1) >"$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}' | tail -1 || true)
  last=$(grep -E '#[0-9]+[[:space:]]+(DONE|pulse|NEW|REDUCE|INITED)' "$log" | tail -1 || true)
  cov=$(echo "$last" | grep -oE 'cov: [0-9]+' || true)
  ft=$(echo "$last" | grep -oE 'ft: [0-9]+' || true)
  if [ $rc -eq 0 ]; then
    echo "fuzz $t: ${execs:-?} executions in $((SECONDS - t0)) s (limit ${secs} s), ${cov:-cov: ?}, ${ft:-ft: ?}, no crash"
  else
    echo "fuzz $t: FAILED after ${execs:-?} executions (exit $rc); last lines:"
    tail -n 30 "$log"
    status=1
  fi
done
exit $status
