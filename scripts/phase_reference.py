#!/usr/bin/env python3
"""Reference values of `motion::cmc::phase`'s tests: phase correlation as the module's doc
states it (mean removed, Hann window, zero padding to powers of two, normalised
cross-power spectrum, inverse transform, peak, parabola per axis), written afresh in float64
on numpy's FFT.

    python3 -m pip install numpy   # the tests' values: numpy 2.4.6
    python3 scripts/phase_reference.py

The test images are sums of polynomial bumps computed with + - * / alone, so both sides
read bit-equal pixels.
Prints, per case, the shift (dx, dy) and the peak's response.
"""
import numpy as np


def bumps(w, h, seed):
    """64 bumps (cx, cy, r, a) over twice the frame, centred on it, from a 31-bit LCG (the
    tests' `bumps`)."""
    state, out = seed, []

    def unit():
        nonlocal state
        state = (state * 1103515245 + 12345) % (1 << 31)
        return state / float(1 << 31)

    for _ in range(64):
        cx, cy = (2.0 * unit() - 0.5) * w, (2.0 * unit() - 0.5) * h
        r, a = 3.0 + 10.0 * unit(), 80.0 * unit() - 40.0
        out.append((cx, cy, r, a))
    return out


def pattern(w, h, dx, dy, seed):
    """128 plus the bumps' sum, each `a (1 - d^2 / r^2)^3` inside its radius, at `p - d`;
    only + - * / in float64, rounded to float32 as the tests' grey levels are."""
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    u, v = x - dx, y - dy
    f = np.full((h, w), 128.0)
    for cx, cy, r, a in bumps(w, h, seed):
        t = 1.0 - ((u - cx) * (u - cx) + (v - cy) * (v - cy)) / (r * r)
        f = f + np.where(t > 0.0, a * (t * t * t), 0.0)
    return f.astype(np.float32).astype(np.float64)


def hann(n):
    if n < 2:
        return np.ones(n)
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * np.arange(n) / (n - 1)))


def spectrum(img):
    h, w = img.shape
    pw, ph = 1 << (w - 1).bit_length(), 1 << (h - 1).bit_length()
    z = np.zeros((ph, pw))
    z[:h, :w] = (img - img.mean()) * np.outer(hann(h), hann(w))
    return np.fft.fft2(z)


def correlate(prev, cur):
    fp, fc = spectrum(prev), spectrum(cur)
    r = fc * np.conj(fp)
    m = np.abs(r)
    r = np.where(m > 1e-12, r / np.where(m > 0, m, 1), 0)
    s = np.real(np.fft.ifft2(r))
    ph, pw = s.shape
    by, bx = np.unravel_index(np.argmax(s), s.shape)

    def sub(l, c, r):
        d = l - 2 * c + r
        return float(np.clip(0.5 * (l - r) / d, -0.5, 0.5)) if d < 0 else 0.0

    c = s[by, bx]
    dx = sub(s[by, (bx - 1) % pw], c, s[by, (bx + 1) % pw])
    dy = sub(s[(by - 1) % ph, bx], c, s[(by + 1) % ph, bx])
    wrap = lambda i, n: i - n if i > n // 2 else i
    return wrap(bx, pw) + dx, wrap(by, ph) + dy, c


CASES = [
    ("160x100 shift (3.4, -2.7)", 160, 100, (3.4, -2.7, 7)),
    ("160x100 shift (40, 17)", 160, 100, (40.0, 17.0, 7)),
    ("37x21 shift (-5.6, 3.2)", 37, 21, (-5.6, 3.2, 7)),
    ("50x1 shift (4.3, 0)", 50, 1, (4.3, 0.0, 7)),
    ("1x40 shift (0, -6.2)", 1, 40, (0.0, -6.2, 7)),
    ("64x48 unrelated frames", 64, 48, (0.0, 0.0, 8)),
]

print("numpy", np.__version__)
for label, w, h, (dx, dy, seed) in CASES:
    sx, sy, resp = correlate(pattern(w, h, 0.0, 0.0, 7), pattern(w, h, dx, dy, seed))
    print(f"{label}: shift ({sx:.6f}, {sy:.6f}) response {resp:.6f}")
