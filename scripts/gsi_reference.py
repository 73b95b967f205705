#!/usr/bin/env python3
"""Reference values of `trackers::postprocess::gsi`'s tests: StrongSORT++'s GSI on the tests'
two tracks, with scikit-learn's GaussianProcessRegressor (fixed RBF length scale, its default
alpha 1e-10, no target normalisation) as the official GSI.py uses it; the linear
interpolation before it is written afresh here.

    python3 -m pip install numpy scikit-learn   # the tests' values: scikit-learn 1.9.1
    python3 scripts/gsi_reference.py

Prints, for each row the tests pin, frame, id, x, y, w, h after GSI (interval 20, tau 10).
"""
import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF


def tracks():
    """The tests' `tracks()`: id 3 on frames 1..=60 but 20..=29 (a 10-frame gap, filled),
    jittered; id 5 on frames 4..=9 and 35..=37 (a 26-frame gap, kept)."""
    rows = []
    for f in range(1, 61):
        if 20 <= f < 30:
            continue
        j = 2.0 if f % 2 == 0 else -2.0
        rows.append((f, 3, f + j, 2.0 * f - j, 10.0 + f % 3, 20.0 + 0.1 * f))
    for f in list(range(4, 10)) + [35, 36, 37]:
        rows.append((f, 5, 100.0 - 3.0 * f, 50.0 + (f % 4), 30.0, 60.0 - 0.5 * f))
    return rows


def interpolate(rows, interval):
    out = []
    rows = sorted(rows, key=lambda r: (r[1], r[0]))
    for k, cur in enumerate(rows):
        prev = rows[k - 1] if k else None
        if prev and prev[1] == cur[1] and prev[0] + 1 < cur[0] < prev[0] + interval:
            span = cur[0] - prev[0]
            for step in range(1, span):
                t = step / span
                out.append((prev[0] + step, cur[1]) +
                           tuple(a + (b - a) * t for a, b in zip(prev[2:], cur[2:])))
        out.append(cur)
    return out


def smooth(rows, tau):
    out = []
    for tid in sorted({r[1] for r in rows}):
        track = [r for r in rows if r[1] == tid]
        n = len(track)
        scale = np.clip(tau * np.log(tau ** 3 / n), 1.0 / tau, tau ** 2)
        t = np.array([r[0] for r in track], dtype=np.float64).reshape(-1, 1)
        cols = []
        for c in range(2, 6):
            gpr = GaussianProcessRegressor(RBF(scale, "fixed"))
            gpr.fit(t, np.array([r[c] for r in track]))
            cols.append(gpr.predict(t))
        out += [(r[0], tid) + tuple(col[i] for col in cols) for i, r in enumerate(track)]
    return out


import sklearn

print("scikit-learn", sklearn.__version__)
res = smooth(interpolate(tracks(), 20), 10.0)
print(len(res), "rows")
for r in res:
    if (r[1], r[0]) in {(3, 1), (3, 19), (3, 24), (3, 30), (3, 45), (3, 60),
                        (5, 4), (5, 9), (5, 35), (5, 37)}:
        print(f"frame {r[0]} id {r[1]}: " + ", ".join(f"{v:.9f}" for v in r[2:]))
