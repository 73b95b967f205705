#!/usr/bin/env python3
"""Scores MOTChallenge results with TrackEval (PyPI trackeval==1.3.0), for cross-checks and
for timing crowdsort's `eval` against it.

Usage: trackeval_reference.py --gt GT_DIR --tracker TRACKER_DIR [--benchmark MOT17]
                              [--seqs A,B] [--json OUT.json]
GT_DIR/<SEQ>/{gt/gt.txt,seqinfo.ini} and TRACKER_DIR/<SEQ>.txt, as `crowdsort eval` takes them.
Prints the seconds TrackEval spent (single process); writes the summary fields as JSON in the
same shape as `crowdsort eval --json`.
"""
import argparse
import json
import os
import time

import numpy as np
import trackeval

FIELDS = ("HOTA DetA AssA DetRe DetPr AssRe AssPr LocA OWTA HOTA(0) LocA(0) HOTALocA(0) MOTA MOTP "
          "MODA CLR_Re CLR_Pr MTR PTR MLR CLR_TP CLR_FN CLR_FP IDSW MT PT ML Frag sMOTA IDF1 IDR "
          "IDP IDTP IDFN IDFP Dets GT_Dets IDs GT_IDs").split()


def summary(res):
    out = {}
    for metric in ("HOTA", "CLEAR", "Identity", "Count"):
        for k, v in res[metric].items():
            if k not in FIELDS:
                continue
            v = np.mean(v) if np.ndim(v) else v
            is_count = metric == "Count" or k in ("CLR_TP", "CLR_FN", "CLR_FP", "IDSW", "MT",
                                                  "PT", "ML", "Frag", "IDTP", "IDFN", "IDFP")
            out[k] = int(v) if is_count else float(v) * 100
    return {k: out[k] for k in FIELDS}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--gt", required=True)
    ap.add_argument("--tracker", required=True)
    ap.add_argument("--benchmark", default="MOT17")
    ap.add_argument("--seqs")
    ap.add_argument("--json")
    a = ap.parse_args()
    tracker_dir = os.path.abspath(a.tracker)
    if a.seqs:
        seqs = a.seqs.split(",")
    else:
        seqs = sorted(s for s in os.listdir(a.gt)
                      if os.path.exists(os.path.join(tracker_dir, s + ".txt")))
    ev_cfg = trackeval.Evaluator.get_default_eval_config()
    ev_cfg.update(USE_PARALLEL=False, PRINT_RESULTS=False, PRINT_CONFIG=False,
                  OUTPUT_SUMMARY=False, OUTPUT_DETAILED=False, PLOT_CURVES=False,
                  OUTPUT_EMPTY_CLASSES=False, TIME_PROGRESS=False, DISPLAY_LESS_PROGRESS=True)
    ds_cfg = trackeval.datasets.MotChallenge2DBox.get_default_dataset_config()
    ds_cfg.update(GT_FOLDER=a.gt, TRACKERS_FOLDER=os.path.dirname(tracker_dir),
                  TRACKERS_TO_EVAL=[os.path.basename(tracker_dir)], TRACKER_SUB_FOLDER="",
                  SKIP_SPLIT_FOL=True, BENCHMARK=a.benchmark, SPLIT_TO_EVAL="train",
                  SEQ_INFO={s: None for s in seqs}, DO_PREPROC=True,
                  OUTPUT_FOLDER="/tmp/trackeval_reference_out", PRINT_CONFIG=False)
    metrics = [trackeval.metrics.HOTA(), trackeval.metrics.CLEAR(), trackeval.metrics.Identity()]
    t0 = time.perf_counter()
    res, _ = trackeval.Evaluator(ev_cfg).evaluate([trackeval.datasets.MotChallenge2DBox(ds_cfg)],
                                                  metrics)
    seconds = time.perf_counter() - t0
    per = res["MotChallenge2DBox"][os.path.basename(tracker_dir)]
    doc = {"sequences": {s: summary(per[s]["pedestrian"]) for s in seqs},
           "combined": summary(per["COMBINED_SEQ"]["pedestrian"])}
    print(f"trackeval seconds: {seconds:.3f}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(doc, fh, indent=1)


if __name__ == "__main__":
    main()
