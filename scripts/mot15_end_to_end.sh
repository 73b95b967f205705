#!/usr/bin/env bash
# End-to-end pipelines on the three MOT15 frame sequences of ../shared (ADL-Rundle-6,
# TUD-Campus, PETS09-S3MF1; every frame): crowdsort computes everything itself (yolov8n int8
# detections at conf 0.1 / NMS 0.7, person only; OSNet x0.25 embeddings of the detections each
# tracker keeps; ECC camera motion for StrongSORT), then each result is scored combined with
# benchmark MOT15. Prints a Markdown table (HOTA, DetA, AssA, MOTA, IDF1, IDSW, end-to-end FPS)
# and the mean ms per frame of each stage on ADL-Rundle-6.
#
# Usage: scripts/mot15_end_to_end.sh [PIPELINE..]   (default: all of them)
#   PIPELINE: bytetrack ocsort deepsort strongsort strongsort++
# Environment: CROWDSORT_SHARED (default ../shared), EXTRA (more `track` flags, e.g.
# "--backend gpu --detect-backend gpu"), KEEP (folder to keep the results and logs in),
# FEATURES (extra cargo features of the build). JPEG decoding uses SIMD when nasm is installed.
set -euo pipefail
cd "$(dirname "$0")/.."
SHARED="${CROWDSORT_SHARED:-../shared}"
FRAMES="$SHARED/data/frames"
SEQS=(ADL-Rundle-6 TUD-Campus PETS09-S3MF1)
OUT="${KEEP:-$(mktemp -d)}"
mkdir -p "$OUT"
PIPELINES=("$@")
[ ${#PIPELINES[@]} -gt 0 ] || PIPELINES=(bytetrack ocsort deepsort strongsort strongsort++)
cargo build --release -q ${FEATURES:+--features $FEATURES}
BIN=./target/release/crowdsort
# The reference pipeline's settings: ByteTrack with match_thresh 0.8, OC-SORT with det_thresh
# 0.5 (the other parameters, and DeepSORT's and StrongSORT's, are the trackers' defaults).
printf 'match_thresh = 0.8\n' >"$OUT/bytetrack.toml"
printf 'det_thresh = 0.5\n' >"$OUT/ocsort.toml"
echo "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg) before the runs; features: ${FEATURES:-none}" >&2
for p in "${PIPELINES[@]}"; do
  args=(--model "$SHARED/models/yolov8n_int8.onnx" --classes person --conf 0.1 --iou 0.7)
  case "$p" in
    bytetrack) args+=(--tracker bytetrack --config "$OUT/bytetrack.toml") ;;
    ocsort) args+=(--tracker ocsort --config "$OUT/ocsort.toml") ;;
    deepsort) args+=(--tracker deepsort --reid "$SHARED/models/osnet_x0_25_msmt17.onnx") ;;
    strongsort) args+=(--tracker strongsort --reid "$SHARED/models/osnet_x0_25_msmt17.onnx") ;;
    strongsort++) args+=(--tracker strongsort --reid "$SHARED/models/osnet_x0_25_msmt17.onnx" --post gsi) ;;
    *) echo "unknown pipeline $p" >&2; exit 2 ;;
  esac
  sources=()
  for s in "${SEQS[@]}"; do sources+=("$FRAMES/$s"); done
  echo "running $p ..." >&2
  t0=$(date +%s.%N)
  # shellcheck disable=SC2086
  "$BIN" track --source "${sources[@]}" "${args[@]}" ${EXTRA:-} --out "$OUT/$p" 2>"$OUT/$p.log" >/dev/null
  t1=$(date +%s.%N)
  echo "$t1 - $t0" | bc >"$OUT/$p.wall"
  "$BIN" eval --gt "$FRAMES" --tracker "$OUT/$p" --seqs "$(IFS=,; echo "${SEQS[*]}")" \
    --benchmark mot15 --json "$OUT/$p.json" >/dev/null 2>&1
done
python3 - "$OUT" "${PIPELINES[@]}" <<'PY'
import json, re, sys
out, pipelines = sys.argv[1], sys.argv[2:]
frames = {"ADL-Rundle-6": 525, "TUD-Campus": 71, "PETS09-S3MF1": 107}
print("| pipeline | HOTA | DetA | AssA | MOTA | IDF1 | IDSW | FPS end to end |")
print("|---|---|---|---|---|---|---|---|")
stages = {}
for p in pipelines:
    m = json.load(open(f"{out}/{p}.json"))["combined"]
    wall = float(open(f"{out}/{p}.wall").read())
    fps = sum(frames.values()) / wall
    print(f"| {p} | {m['HOTA']:.2f} | {m['DetA']:.2f} | {m['AssA']:.2f} | {m['MOTA']:.2f} "
          f"| {m['IDF1']:.2f} | {int(m['IDSW'])} | {fps:.1f} |")
    # The first per-stage block of the log is ADL-Rundle-6's (the first source).
    log = open(f"{out}/{p}.log").read()
    block = log.split("per-stage time")[1].split("end to end")[0]
    stages[p] = dict(re.findall(r"^\s+(\S.*?)\s+([\d.]+) ms/frame", block, re.M))
names = []
for p in pipelines:
    names += [n for n in stages[p] if n not in names]
print()
print("mean ms per frame on ADL-Rundle-6 (stages overlap across threads):")
print()
print("| pipeline | " + " | ".join(names) + " |")
print("|---|" + "---|" * len(names))
for p in pipelines:
    print(f"| {p} | " + " | ".join(stages[p].get(n, "-") for n in names) + " |")
PY
echo "results and logs: $OUT" >&2
