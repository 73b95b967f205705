#!/usr/bin/env python3
"""Reference values of `motion::cmc::ecc`'s tests: cv2.findTransformECC on the tests' 64 x 48
float pattern (rebuilt here in float32), from the identity, gaussFiltSize 1.

    python3 -m pip install numpy opencv-python-headless   # the tests' values: OpenCV 5.1.0
    python3 scripts/ecc_reference.py

Prints, per case, the correlation OpenCV returns and the 2x3 warp (row-major): with
(COUNT | EPS, 100, 1e-7) as the tests' CRITERIA, and with COUNT alone at 3 iterations.
"""
import cv2
import numpy as np


def pattern(dx, dy, angle):
    f = np.float32
    c, s = f(np.cos(f(angle))), f(np.sin(f(angle)))
    y, x = np.mgrid[0:48, 0:64].astype(np.float32)
    u, v = x - f(dx) - f(32), y - f(dy) - f(24)
    u, v = c * u + s * v + f(32), -s * u + c * v + f(24)
    return (f(128) + f(50) * np.sin(f(0.21) * u) * np.cos(f(0.17) * v)
            + f(30) * np.sin(f(0.05) * (u + f(2) * v))).astype(np.float32)


MOTIONS = {"translation": cv2.MOTION_TRANSLATION, "euclidean": cv2.MOTION_EUCLIDEAN,
           "affine": cv2.MOTION_AFFINE}
CASES = [("shift (1.3, -0.8)", (1.3, -0.8, 0.0), ["translation", "euclidean", "affine"]),
         ("rotation 0.02", (0.0, 0.0, 0.02), ["euclidean"])]

print("opencv", cv2.__version__)
tmpl = pattern(0.0, 0.0, 0.0)
for label, args, motions in CASES:
    img = pattern(*args)
    for name in motions:
        for crit, tag in [((cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-7), "100/1e-7"),
                          ((cv2.TERM_CRITERIA_COUNT, 3, 0), "3 iterations")]:
            warp = np.eye(2, 3, dtype=np.float32)
            rho, warp = cv2.findTransformECC(tmpl, img, warp, MOTIONS[name], crit, None, 1)
            print(f"{label} {name} {tag}: rho {rho:.7f} warp {[float(f'{v:.7g}') for v in warp.flatten()]}")

# The first stop test runs against rho = -1 and last_rho = -eps: with eps above 0.5 OpenCV
# runs no iteration.
img = pattern(1.3, -0.8, 0.0)
for eps in (0.4, 0.75):
    warp = np.eye(2, 3, dtype=np.float32)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, eps)
    rho, warp = cv2.findTransformECC(tmpl, img, warp, cv2.MOTION_EUCLIDEAN, crit, None, 1)
    print(f"shift euclidean eps {eps}: rho {rho:.7f} warp {[float(f'{v:.7g}') for v in warp.flatten()]}")

# An inverted input: OpenCV raises StsNoConv ("the correlation is going to be minimized").
inverted = (np.float32(255) - img).astype(np.float32)
for name, motion in MOTIONS.items():
    try:
        cv2.findTransformECC(tmpl, inverted, np.eye(2, 3, dtype=np.float32), motion,
                             (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-7), None, 1)
        print(f"inverted {name}: converged")
    except cv2.error as e:
        print(f"inverted {name}: error {e.code} (StsNoConv is -7)")
