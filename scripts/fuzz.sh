#!/usr/bin/env bash
# Runs every cargo-fuzz target of fuzz/ (or the ones named) for SECONDS each, niced, and prints
# a table: target / executions / exec/s / result. Needs the nightly toolchain and cargo-fuzz
# (`cargo install cargo-fuzz`). New inputs go to fuzz/work/<target>/ (git-ignored), seeded
# from fuzz/corpus/<target>/ and fuzz/regressions/<target>/; crashes to fuzz/artifacts/.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     # default 60 s, every target
#   FUZZ_RUNS=1000000 scripts/fuzz.sh 0 npy              # a fixed number of executions
set -euo pipefail
cd "$(dirname "$0")/../fuzz"

secs="${1:-60}"
shift || true
if [ "$#" -gt 0 ]; then
  targets=("$@")
else
  mapfile -t targets < <(cargo +nightly fuzz list)
fi

# Longest input per target: a few lines / a small header / a small image.
max_len() {
  case "$1" in
    images) echo 16384 ;;
    seqinfo | tracker_config) echo 2048 ;;
    *) echo 4096 ;;
  esac
}

nice -n 15 cargo +nightly fuzz build >&2
mkdir -p work
printf '%-16s %14s %10s  %s\n' target executions exec/s result
status=0
for t in "${targets[@]}"; do
  mkdir -p "work/$t" "corpus/$t" "regressions/$t"
  if [ -n "${FUZZ_RUNS:-}" ]; then limit="-runs=$FUZZ_RUNS"; else limit="-max_total_time=$secs"; fi
  log="work/$t.log"
  start=$(date +%s)
  if nice -n 15 cargo +nightly fuzz run "$t" "work/$t" "corpus/$t" "regressions/$t" -- \
    "$limit" -rss_limit_mb=2048 -timeout=10 -max_len="$(max_len "$t")" \
    -print_final_stats=1 >"$log" 2>&1; then
    result=ok
  else
    result="FAILED (see fuzz/$log)"
    status=1
  fi
  elapsed=$(($(date +%s) - start))
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n1)
  printf '%-16s %14s %10s  %s (%ss)\n' "$t" "${execs:-?}" "${rate:-?}" "$result" "$elapsed"
done
exit "$status"
