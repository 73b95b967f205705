#!/usr/bin/env python3
"""Generates the built-in demo data under assets/demo (standard library only, deterministic).

A synthetic crowd walks across a 1280x720 view for 150 frames. Written out:
  assets/demo/gt/DEMO-<n>/{gt/gt.txt, seqinfo.ini}   ground truth in MOT17 layout, with some
                                                     distractor-class and zero-flagged rows
  assets/demo/gt/DEMO-<n>/det/det.txt                noisy detections (misses, false positives,
                                                     jitter), 10-column layout, unsorted
  assets/demo/gt/DEMO-<n>/reference/features.npy    float32 [N, 16] appearance embeddings (one
                                                     per det.txt line: a unit vector per person
                                                     plus noise; random for false positives)
  assets/demo/gt/DEMO-<n>/reference/ecc.json        per-frame camera warps (a static camera: the
                                                     identity with sub-pixel jitter)
  assets/demo/tracker/DEMO-<n>.txt                   an imperfect tracker's output (id switches,
                                                     fragments, jitter) to evaluate
Run: python3 scripts/make_demo.py
"""
import json
import math
import os
import random
import struct

W, H, FRAMES = 1280, 720, 150
DIM = 16
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "assets", "demo")


def walkers(rng, n):
    people = []
    for pid in range(1, n + 1):
        h = rng.uniform(60, 220)
        w = h * rng.uniform(0.35, 0.5)
        x, y = rng.uniform(-w, W), rng.uniform(0, H - h)
        vx, vy = rng.uniform(-4, 4), rng.uniform(-1, 1)
        start = rng.randint(1, FRAMES // 2)
        end = min(FRAMES, start + rng.randint(30, FRAMES))
        cls, flag = 1, 1
        r = rng.random()
        if r < 0.08:
            cls = rng.choice([2, 7, 8, 12])
        elif r < 0.12:
            flag = 0
        people.append(dict(id=pid, x=x, y=y, w=w, h=h, vx=vx, vy=vy, start=start, end=end,
                           cls=cls, flag=flag))
    return people


def boxes(person):
    out = {}
    for f in range(person["start"], person["end"] + 1):
        t = f - person["start"]
        x = person["x"] + person["vx"] * t
        y = person["y"] + person["vy"] * t
        s = 1 + 0.002 * t
        out[f] = (x, y, person["w"] * s, person["h"] * s)
    return out


def unit(v):
    n = math.sqrt(sum(x * x for x in v)) or 1.0
    return [x / n for x in v]


def write_npy(path, rows):
    """A float32 little-endian C-order .npy file (format version 1.0)."""
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (%d, %d), }" % (len(rows), DIM)
    header += " " * (63 - (10 + len(header)) % 64) + "\n"
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as fh:
        fh.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode())
        fh.write(b"".join(struct.pack("<%df" % DIM, *r) for r in rows))


def write(path, lines):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def sequence(name, seed, n):
    rng = random.Random(seed)
    people = walkers(rng, n)
    gt, det, trk = [], [], []
    next_tid = 1000
    looks = {p["id"]: unit([rng.gauss(0, 1) for _ in range(DIM)]) for p in people}
    for p in people:
        tid = next_tid
        next_tid += 1
        for f, (x, y, w, h) in sorted(boxes(p).items()):
            vis = round(rng.uniform(0.1, 1.0), 2)
            gt.append(f"{f},{p['id']},{x:.2f},{y:.2f},{w:.2f},{h:.2f},{p['flag']},{p['cls']},{vis}")
            if rng.random() < 0.85:
                j = lambda s: rng.gauss(0, s)
                score = 1.0 - 0.35 * rng.random() ** 2
                emb = unit([a + rng.gauss(0, 0.08) for a in looks[p["id"]]])
                det.append((f"{f},-1,{x + j(3):.2f},{y + j(3):.2f},{w * (1 + j(0.04)):.2f},"
                            f"{h * (1 + j(0.04)):.2f},{score:.3f},-1,-1,-1", emb))
            if rng.random() < 0.01:  # id switch / fragment
                tid = next_tid
                next_tid += 1
            if rng.random() < 0.9:
                j = lambda s: rng.gauss(0, s)
                trk.append((f, tid, x + j(4), y + j(4), w * (1 + j(0.05)), h * (1 + j(0.05))))
    for f in range(1, FRAMES + 1):
        for _ in range(rng.randint(0, 3)):
            w = rng.uniform(20, 80)
            x, y = rng.uniform(0, W - w), rng.uniform(0, H - 2 * w)
            emb = unit([rng.gauss(0, 1) for _ in range(DIM)])
            det.append((f"{f},-1,{x:.2f},{y:.2f},{w:.2f},{2 * w:.2f},{rng.uniform(0.1, 0.65):.3f},"
                        "-1,-1,-1", emb))
        if rng.random() < 0.5:
            w = rng.uniform(20, 80)
            trk.append((f, next_tid, rng.uniform(0, W - w), rng.uniform(0, H - 2 * w), w, 2 * w))
            next_tid += 1
    rng.shuffle(det)
    seq = os.path.join(ROOT, "gt", name)
    write(os.path.join(seq, "gt", "gt.txt"), gt)
    write(os.path.join(seq, "det", "det.txt"), [line for line, _ in det])
    write_npy(os.path.join(seq, "reference", "features.npy"), [emb for _, emb in det])
    warps = {str(f): [[1.0, 0.0, round(rng.gauss(0, 0.2), 3)], [0.0, 1.0, round(rng.gauss(0, 0.2), 3)],
                      [0.0, 0.0, 1.0]] for f in range(2, FRAMES + 1)}
    with open(os.path.join(seq, "reference", "ecc.json"), "w") as fh:
        json.dump({name: warps}, fh)
    write(os.path.join(seq, "seqinfo.ini"), [
        "[Sequence]", f"name={name}", "imDir=img1", "frameRate=30", f"seqLength={FRAMES}",
        f"imWidth={W}", f"imHeight={H}", "imExt=.jpg"])
    trk.sort()
    write(os.path.join(ROOT, "tracker", name + ".txt"),
          [f"{f},{i},{x:.2f},{y:.2f},{w:.2f},{h:.2f},1,-1,-1,-1" for f, i, x, y, w, h in trk])


if __name__ == "__main__":
    sequence("DEMO-01", 1, 30)
    sequence("DEMO-02", 2, 60)
