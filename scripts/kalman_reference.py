#!/usr/bin/env python3
"""Regenerate the float64 Kalman reference constants of tests/motion.rs.

numpy only. The filters are written here from their published equations, not from any
tracker's code:

* xyah (DeepSORT, Wojke 2017; StrongSORT, Du 2023): state (x, y, a, h, vx, vy, va, vh),
  box centre, aspect w/h, height; constant velocity (dt = 1). Noise is relative to the
  height h (w_p = 1/20, w_v = 1/160):
    initiate  P0 = diag([2 w_p h, 2 w_p h, 1e-2, 2 w_p h, 10 w_v h, 10 w_v h, 1e-5, 10 w_v h]^2)
    predict   Q  = diag([w_p h, w_p h, 1e-2, w_p h, w_v h, w_v h, 1e-5, w_v h]^2), h = mean[3]
              before the step; x = F x, P = F P F^T + Q
    update    R  = diag([w_p h, w_p h, 1e-1, w_p h]^2), h = predicted mean[3];
              NSA (StrongSORT): every std of R times (1 - confidence);
              S = H P H^T + R, K = P H^T S^-1, x += K (z - H x), P -= K S K^T
    gating    squared Mahalanobis distance d^T S^-1 d of each measurement to the projection
              (H x, S) (first two coordinates only with only_position)
* xysr (SORT, Bewley 2016, a filterpy-style linear filter): state (x, y, s, r, vx, vy, vs),
  centre, area s = w h, aspect r = w/h; constant velocity on x, y, s (r is static);
    R  = diag(1, 1, 10, 10)
    P0 = diag(10, 10, 10, 10, 1e4, 1e4, 1e4)
    Q  = diag(1, 1, 1, 1, 0.01, 0.01, 1e-4)   (identity, velocities x 0.01, vs x 0.01 again)
    predict: area-velocity guard (vs = 0 when s + vs <= 0), then x = F x, P = F P F^T + Q
    update:  y = z - H x, S = H P H^T + R, K = P H^T S^-1, x += K y,
             P = (I - K H) P (I - K H)^T + K R K^T  (Joseph form)

The sequence is the test's: initiate from tlwh [100, 200, 50, 120], predict, then twice
{update, predict} with the detections below. Prints the `reference` module of tests/motion.rs
(every constant with repr(), i.e. the shortest text that reads back to the same float64).

Usage: python3 scripts/kalman_reference.py     (numpy >= 1.20)
"""

import numpy as np

INIT = [100.0, 200.0, 50.0, 120.0]
SEQ = [([104.0, 203.0, 52.0, 118.0], 0.9), ([109.0, 205.0, 51.0, 121.0], 0.6)]
GATE_DETS = [[110.0, 207.0, 50.0, 120.0], [130.0, 200.0, 60.0, 100.0]]
W_P, W_V = 1.0 / 20.0, 1.0 / 160.0


def f32(v):
    """The test feeds float32 boxes: the references start from the same values."""
    return [float(np.float32(x)) for x in v]


def tlwh_to_xyah(t):
    x, y, w, h = t
    return np.array([x + w / 2.0, y + h / 2.0, w / h, h])


def tlwh_to_xysr(t):
    x, y, w, h = t
    return np.array([x + w / 2.0, y + h / 2.0, w * h, w / h])


class Xyah:
    def __init__(self, tlwh, nsa=False):
        z = tlwh_to_xyah(tlwh)
        h = z[3]
        self.nsa = nsa
        self.x = np.concatenate([z, np.zeros(4)])
        std = [2 * W_P * h, 2 * W_P * h, 1e-2, 2 * W_P * h,
               10 * W_V * h, 10 * W_V * h, 1e-5, 10 * W_V * h]
        self.P = np.diag(np.square(std))
        self.F = np.eye(8)
        self.F[:4, 4:] = np.eye(4)
        self.H = np.eye(4, 8)

    def predict(self):
        h = self.x[3]
        std = [W_P * h, W_P * h, 1e-2, W_P * h, W_V * h, W_V * h, 1e-5, W_V * h]
        self.x = self.F @ self.x
        self.P = self.F @ self.P @ self.F.T + np.diag(np.square(std))

    def project(self, conf=None):
        h = self.x[3]
        std = np.array([W_P * h, W_P * h, 1e-1, W_P * h])
        if self.nsa and conf is not None:
            std = (1.0 - conf) * std
        S = self.H @ self.P @ self.H.T + np.diag(np.square(std))
        return self.H @ self.x, S

    def update(self, tlwh, conf):
        mean, S = self.project(conf)
        K = np.linalg.solve(S, self.H @ self.P).T  # P H^T S^-1 (S symmetric)
        self.x = self.x + K @ (tlwh_to_xyah(tlwh) - mean)
        self.P = self.P - K @ S @ K.T

    def gating(self, dets, only_position):
        mean, S = self.project()
        d = np.array([tlwh_to_xyah(t) for t in dets]) - mean
        if only_position:
            d, S = d[:, :2], S[:2, :2]
        return [float(v @ np.linalg.solve(S, v)) for v in d]


class Xysr:
    def __init__(self, tlwh):
        self.x = np.concatenate([tlwh_to_xysr(tlwh), np.zeros(3)])
        self.P = np.diag([10.0, 10.0, 10.0, 10.0, 1e4, 1e4, 1e4])
        self.Q = np.diag([1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 1e-4])
        self.R = np.diag([1.0, 1.0, 10.0, 10.0])
        self.F = np.eye(7)
        self.F[0, 4] = self.F[1, 5] = self.F[2, 6] = 1.0
        self.H = np.eye(4, 7)

    def predict(self):
        if self.x[6] + self.x[2] <= 0:
            self.x[6] = 0.0
        self.x = self.F @ self.x
        self.P = self.F @ self.P @ self.F.T + self.Q

    def update(self, tlwh, _conf=None):
        y = tlwh_to_xysr(tlwh) - self.H @ self.x
        PHT = self.P @ self.H.T
        S = self.H @ PHT + self.R
        K = PHT @ np.linalg.inv(S)
        self.x = self.x + K @ y
        I_KH = np.eye(7) - K @ self.H
        self.P = I_KH @ self.P @ I_KH.T + K @ self.R @ K.T


def run(kf):
    """The confidences enter as the decimals 0.9 and 0.6 (float64), the boxes as float32."""
    kf.predict()
    for t, c in SEQ:
        kf.update(f32(t), c)
        kf.predict()
    return kf


def shrink():
    kf = Xysr([0.0, 0.0, 100.0, 100.0])
    kf.predict()
    for t in ([0.0, 0.0, 60.0, 60.0], [0.0, 0.0, 20.0, 20.0]):
        kf.update(t)
        kf.predict()
    for _ in range(3):
        kf.predict()
    return kf


def line(name, values):
    body = ", ".join(repr(float(v)) for v in np.ravel(values))
    return f"    pub const {name}: [f64; {np.size(values)}] = [{body}];"


def main():
    xyah = run(Xyah(f32(INIT)))
    nsa = run(Xyah(f32(INIT), nsa=True))
    sort = run(Xysr(f32(INIT)))
    small = shrink()
    dets = [f32(d) for d in GATE_DETS]
    print("#[rustfmt::skip]")
    print("mod reference {")
    print(line("XYAH_MEAN", xyah.x))
    print(line("XYAH_COV", xyah.P))
    print(line("XYAH_GATE4", xyah.gating(dets, False)))
    print(line("XYAH_GATE2", xyah.gating(dets, True)))
    print(line("NSA_MEAN", nsa.x))
    print(line("NSA_COV", nsa.P))
    print(line("XYSR_MEAN", sort.x))
    print(line("XYSR_COV", sort.P))
    print(line("SHRINK_MEAN", small.x))
    print(line("SHRINK_COV", small.P))
    print("}")


if __name__ == "__main__":
    main()
