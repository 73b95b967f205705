#!/usr/bin/env python3
"""Reference values of `motion::cmc::prepare`'s `resizes_match_opencv` test.

Builds the test's 23 x 17 RGB card, converts it to grey with OpenCV (BGR2GRAY, the fixed
point StrongSORT's ECC helper uses), and prints five grey values, then
cv2.resize(fx = fy = 0.3) with INTER_LINEAR (uint8) and, on the grey as float32, INTER_AREA
(4 decimals).

    python3 -m pip install numpy opencv-python-headless   # the test's values: OpenCV 5.1.0
    python3 scripts/cmc_prepare_reference.py
"""
import cv2
import numpy as np

W, H, SCALE = 23, 17, 0.3
x = np.arange(W)[None, :]
y = np.arange(H)[:, None]
r = (x * 37 + y * 11) % 256
g = (x * 13 + y * 29 + 7) % 256
b = (x * x + 3 * y * y) % 256
bgr = np.stack([b, g, r], -1).astype(np.uint8)
grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
print("opencv", cv2.__version__)
print("grey at (0,0) (22,0) (0,16) (22,16) (11,8)",
      [int(grey[y, x]) for x, y in [(0, 0), (22, 0), (0, 16), (22, 16), (11, 8)]])
linear = cv2.resize(grey, (0, 0), fx=SCALE, fy=SCALE, interpolation=cv2.INTER_LINEAR)
print("linear", linear.shape, linear.flatten().tolist())
area = cv2.resize(grey.astype(np.float32), (0, 0), fx=SCALE, fy=SCALE,
                  interpolation=cv2.INTER_AREA)
print("area", area.shape, [round(float(v), 4) for v in area.flatten()])
