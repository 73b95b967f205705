#!/usr/bin/env python3
"""Regenerates the expected pairs of `SCIPY_CASES` in `src/association/assignment.rs`.

Reads the `"rows cols | costs | pairs"` lines from that file, solves each matrix with SciPy's
`linear_sum_assignment` (`i` is +inf) and prints the line with SciPy's pairs, marking any line
whose pinned pairs differ. Needs numpy and scipy (the pins were made with scipy 1.17.0):

    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install scipy==1.17.0
    /tmp/venv/bin/python scripts/scipy_assignment_cases.py
"""
import pathlib
import re
import sys

import numpy as np
from scipy.optimize import linear_sum_assignment

SRC = pathlib.Path(__file__).resolve().parent.parent / "src/association/assignment.rs"


def main() -> int:
    text = SRC.read_text()
    block = text.split("const SCIPY_CASES", 1)[1].split("];", 1)[0]
    differ = 0
    for line in re.findall(r'"([^"]+)"', block):
        dims, costs, pinned = (part.strip() for part in line.split("|"))
        rows, cols = (int(v) for v in dims.split())
        values = [float("inf") if t == "i" else float(t) for t in costs.split()]
        r, c = linear_sum_assignment(np.array(values).reshape(rows, cols))
        pairs = " ".join(f"{i},{j}" for i, j in zip(r.tolist(), c.tolist()))
        mark = "" if pairs == pinned else f"   <- pinned: {pinned}"
        differ += bool(mark)
        print(f"{dims} | {costs} | {pairs}{mark}")
    print(f"scipy {__import__('scipy').__version__}: {differ} line(s) differ", file=sys.stderr)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
