#!/usr/bin/env python3
"""Score distribution of a detector's person boxes on MOTChallenge frames, for choosing tracker
thresholds (the YOLOv8 presets in assets/configs/*_yolov8.toml). Standard library only.

Usage: yolov8_thresholds.py GT_ROOT DETS.json [DETS.json ...]
Each DETS.json is `crowdsort detect --json` output for GT_ROOT/<SEQ>/img1 (the file name holds
SEQ: det_<SEQ>.json). Boxes are matched greedily by score to the pedestrians of gt/gt.txt
(class 1, flag 1) at IoU >= 0.5; a box on an ignored person (flag 0, or classes 2, 7, 8, 12:
person on vehicle, static person, distractor, reflection) counts neither way. Prints the
precision of the boxes in each score band and the score quantiles of the true positives.
"""
import json
import os
import sys


def iou(a, b):
    ax2, ay2, bx2, by2 = a[0] + a[2], a[1] + a[3], b[0] + b[2], b[1] + b[3]
    iw = max(0.0, min(ax2, bx2) - max(a[0], b[0]))
    ih = max(0.0, min(ay2, by2) - max(a[1], b[1]))
    inter = iw * ih
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


def main():
    root, files = sys.argv[1], sys.argv[2:]
    scored = []  # (score, 1 for a true positive, 0 for a false positive)
    for path in files:
        seq = os.path.basename(path)[len("det_"):-len(".json")]
        gt = {}
        for line in open(os.path.join(root, seq, "gt", "gt.txt")):
            f, i, x, y, w, h, flag, cls = line.split(",")[:8]
            care = int(float(flag)) == 1 and int(float(cls)) == 1
            ignore = not care and (int(float(cls)) in (1, 2, 7, 8, 12))
            if care or ignore:
                gt.setdefault(int(f), []).append(((float(x), float(y), float(w), float(h)), care))
        for frame in json.load(open(path)):
            people = gt.get(frame["frame"], [])
            used = [False] * len(people)
            for b in sorted(frame["boxes"], key=lambda b: -b["score"]):
                box = (b["x"], b["y"], b["w"], b["h"])
                best, k = 0.5, None
                for j, (g, _) in enumerate(people):
                    if not used[j] and iou(box, g) >= best:
                        best, k = iou(box, g), j
                if k is None:
                    scored.append((b["score"], 0))
                    continue
                used[k] = True
                if people[k][1]:
                    scored.append((b["score"], 1))
    scored.sort()
    print(f"{len(scored)} boxes, {sum(t for _, t in scored)} true positives")
    print("score band   boxes  precision")
    for lo in [0.1 + 0.05 * k for k in range(18)]:
        band = [t for s, t in scored if lo <= s < lo + 0.05]
        if band:
            print(f"{lo:.2f}-{lo + 0.05:.2f} {len(band):7d}  {sum(band) / len(band):9.3f}")
    tps = [s for s, t in scored if t]
    print("true-positive score quantiles:")
    for q in (0.1, 0.25, 0.5, 0.75, 0.9):
        print(f"  {q:.2f}: {tps[int(q * (len(tps) - 1))]:.3f}")
    for thr in (0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8):
        kept = [t for s, t in scored if s >= thr]
        print(f"score >= {thr:.2f}: {len(kept)} boxes ({100 * sum(kept) / max(1, len(tps)):.0f}% of the "
              f"true positives), precision {sum(kept) / max(1, len(kept)):.3f}")


if __name__ == "__main__":
    main()
