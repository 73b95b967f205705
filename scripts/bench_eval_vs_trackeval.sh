#!/usr/bin/env bash
# Times `crowdsort eval` against TrackEval (PyPI trackeval==1.3.0, single process) on the same
# input, in one run, and checks that both give the same combined HOTA/MOTA/IDF1.
# Default input: the one-id-per-box tracker on the 7 MOT17 FRCNN train sequences of ../shared.
# Usage: scripts/bench_eval_vs_trackeval.sh [GT_DIR TRACKER_DIR [BENCHMARK]]
set -euo pipefail
cd "$(dirname "$0")/.."
SHARED="${CROWDSORT_SHARED:-../shared}"
GT="${1:-$SHARED/data/MOT17}"
TRK="${2:-$SHARED/data/golden/trackers/det_uniqueid_FRCNN/data}"
BENCH="${3:-MOT17}"
VENV="${CROWDSORT_VENV:-.cache/venv}"
if [ ! -x "$VENV/bin/python" ] || ! "$VENV/bin/python" -c "import trackeval" 2>/dev/null; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q --no-deps trackeval==1.3.0
  "$VENV/bin/pip" install -q numpy scipy tabulate
fi
cargo build --release -q
OUT=$(mktemp -d)
t0=$(date +%s.%N)
./target/release/crowdsort eval --gt "$GT" --tracker "$TRK" --benchmark "$BENCH" --json "$OUT/ours.json" >/dev/null 2>&1
t1=$(date +%s.%N)
"$VENV/bin/python" scripts/trackeval_reference.py --gt "$GT" --tracker "$TRK" --benchmark "$BENCH" --json "$OUT/trackeval.json" >/dev/null 2>&1
t2=$(date +%s.%N)
"$VENV/bin/python" -W ignore - "$OUT" "$t0" "$t1" "$t2" <<'PY'
import json, sys
out, t0, t1, t2 = sys.argv[1], *map(float, sys.argv[2:])
a, b = (json.load(open(f"{out}/{n}.json"))["combined"] for n in ("ours", "trackeval"))
ours, theirs = t1 - t0, t2 - t1
print(f"{'':12} {'seconds':>9} {'HOTA':>9} {'MOTA':>9} {'IDF1':>9}")
print(f"{'crowdsort':12} {ours:9.3f} {a['HOTA']:9.4f} {a['MOTA']:9.4f} {a['IDF1']:9.4f}")
print(f"{'TrackEval':12} {theirs:9.3f} {b['HOTA']:9.4f} {b['MOTA']:9.4f} {b['IDF1']:9.4f}")
print(f"speed-up: {theirs / ours:.1f}x (wall clock, whole process including start-up and file reading)")
worst = max(abs(a[k] - b[k]) / max(1.0, abs(b[k])) for k in b)
print(f"largest relative difference over all {len(b)} fields: {worst:.2e}")
PY
rm -rf "$OUT"
