#!/usr/bin/env bash
# Times `crowdsort eval` against TrackEval (PyPI trackeval==1.3.0, single process) on the same
# input, in one run, and checks that both give the same values on every summary field.
# Each side runs REPEAT times (default 3, whole process each time); the median is reported.
#
# Usage: scripts/bench_eval_vs_trackeval.sh [GT_DIR TRACKER_DIR [BENCHMARK]]
#        scripts/bench_eval_vs_trackeval.sh --bytetrack
# Default input: the one-id-per-box tracker on the 7 MOT17 FRCNN train sequences of ../shared.
# --bytetrack: a realistic tracker output instead, crowdsort's own ByteTrack (defaults) on the
# same 7 sequences with their FRCNN public detections, written to a temporary folder first.
set -euo pipefail
cd "$(dirname "$0")/.."
SHARED="${CROWDSORT_SHARED:-../shared}"
REPEAT="${REPEAT:-3}"
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
VENV="${CROWDSORT_VENV:-.cache/venv}"
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import trackeval" >/dev/null 2>&1; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q --no-deps trackeval==1.3.0
  # The versions the README's figures were measured with (TrackEval's speed depends on them).
  "$VENV/bin/pip" install -q numpy==2.4.6 scipy==1.17.1 tabulate==0.10.0
fi
cargo build --release -q
if [ "${1:-}" = "--bytetrack" ]; then
  GT="$SHARED/data/MOT17"
  TRK="$OUT/bytetrack"
  BENCH=MOT17
  SEQS=MOT17-02-FRCNN,MOT17-04-FRCNN,MOT17-05-FRCNN,MOT17-09-FRCNN,MOT17-10-FRCNN,MOT17-11-FRCNN,MOT17-13-FRCNN
  ./target/release/crowdsort track --dets "$GT" --seqs "$SEQS" --tracker bytetrack --out "$TRK" >/dev/null 2>&1
  echo "input: crowdsort bytetrack on $SEQS ($(cat "$TRK"/*.txt | wc -l) result rows)"
else
  GT="${1:-$SHARED/data/MOT17}"
  TRK="${2:-$SHARED/data/golden/trackers/det_uniqueid_FRCNN/data}"
  BENCH="${3:-MOT17}"
  echo "input: $TRK ($(cat "$TRK"/*.txt | wc -l) result rows)"
fi
echo "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg) before the run"
times() {  # times NAME CMD...: runs CMD REPEAT times, appends the wall seconds to $OUT/NAME
  for _ in $(seq "$REPEAT"); do
    local t0 t1
    t0=$(date +%s.%N)
    "${@:2}" >/dev/null 2>&1
    t1=$(date +%s.%N)
    echo "$t1 - $t0" | bc >>"$OUT/$1"
  done
}
times ours ./target/release/crowdsort eval --gt "$GT" --tracker "$TRK" --benchmark "$BENCH" --json "$OUT/ours.json"
times theirs "$VENV/bin/python" scripts/trackeval_reference.py --gt "$GT" --tracker "$TRK" --benchmark "$BENCH" --json "$OUT/trackeval.json"
"$VENV/bin/python" -W ignore - "$OUT" <<'PY'
import json, statistics, sys
out = sys.argv[1]
a, b = (json.load(open(f"{out}/{n}.json"))["combined"] for n in ("ours", "trackeval"))
ours, theirs = (statistics.median(float(x) for x in open(f"{out}/{n}")) for n in ("ours", "theirs"))
runs = len(open(f"{out}/ours").read().split())
print(f"{'':12} {'seconds':>9} {'HOTA':>9} {'MOTA':>9} {'IDF1':>9}   (median of {runs} runs each)")
print(f"{'crowdsort':12} {ours:9.3f} {a['HOTA']:9.4f} {a['MOTA']:9.4f} {a['IDF1']:9.4f}")
print(f"{'TrackEval':12} {theirs:9.3f} {b['HOTA']:9.4f} {b['MOTA']:9.4f} {b['IDF1']:9.4f}")
print(f"speed-up: {theirs / ours:.1f}x (wall clock, whole process including start-up and file reading)")
worst = max(abs(a[k] - b[k]) / max(1.0, abs(b[k])) for k in b)
print(f"largest relative difference over all {len(b)} fields: {worst:.2e}")
PY
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
