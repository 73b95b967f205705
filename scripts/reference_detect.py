#!/usr/bin/env python3
"""Reference YOLOv8 pipeline for cross-checking `crowdsort detect`.

Ultralytics' steps, written out with OpenCV and onnxruntime only: cv2.imread (libjpeg-turbo),
the letterbox (INTER_LINEAR resize, grey 114, padding round(d -/+ 0.1)), RGB CHW float in 0..1,
the ONNX model, best class per anchor, confidence threshold and per-class NMS.

    pip install onnxruntime==1.32.0 opencv-python-headless numpy
    python3 scripts/reference_detect.py MODEL.onnx IMAGE [--conf 0.25] [--iou 0.7]

Prints one line per box: class, score, x1 y1 x2 y2 in image pixels, in descending score.
"""
import argparse

import cv2
import numpy as np
import onnxruntime as ort


def letterbox(img, size):
    h, w = img.shape[:2]
    r = min(size / h, size / w)
    nw, nh = round(w * r), round(h * r)
    dw, dh = (size - nw) / 2, (size - nh) / 2
    out = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_LINEAR)
    top, bottom = round(dh - 0.1), round(dh + 0.1)
    left, right = round(dw - 0.1), round(dw + 0.1)
    out = cv2.copyMakeBorder(out, top, bottom, left, right, cv2.BORDER_CONSTANT,
                             value=(114, 114, 114))
    return out, r, left, top


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("image")
    ap.add_argument("--conf", type=float, default=0.25)
    ap.add_argument("--iou", type=float, default=0.7)
    ap.add_argument("--size", type=int, default=640)
    args = ap.parse_args()

    img = cv2.imread(args.image)
    lb, r, left, top = letterbox(img, args.size)
    x = lb[:, :, ::-1].transpose(2, 0, 1)[None].astype(np.float32) / 255.0
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 2
    sess = ort.InferenceSession(args.model, opts, providers=["CPUExecutionProvider"])
    head = sess.run(None, {sess.get_inputs()[0].name: x})[0][0]

    scores, classes = head[4:].max(0), head[4:].argmax(0)
    keep = scores > args.conf
    cx, cy, bw, bh = head[:4, keep]
    xywh = np.stack([cx - bw / 2, cy - bh / 2, bw, bh], 1)
    s, c = scores[keep], classes[keep]
    idx = np.array(cv2.dnn.NMSBoxesBatched(xywh.tolist(), s.tolist(), c.tolist(),
                                           args.conf, args.iou)).flatten()
    hgt, wid = img.shape[:2]
    for i in sorted(idx, key=lambda i: -s[i]):
        x1 = np.clip((xywh[i, 0] - left) / r, 0, wid)
        y1 = np.clip((xywh[i, 1] - top) / r, 0, hgt)
        x2 = np.clip((xywh[i, 0] + xywh[i, 2] - left) / r, 0, wid)
        y2 = np.clip((xywh[i, 1] + xywh[i, 3] - top) / r, 0, hgt)
        print(f"{c[i]} {s[i]:.3f} {x1:.1f} {y1:.1f} {x2:.1f} {y2:.1f}")


if __name__ == "__main__":
    main()
