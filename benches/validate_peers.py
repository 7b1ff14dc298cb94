"""OpenPIV windef on one pair for `tecpiv validate --peers PYTHON`: writes the vectors as CSV
(x, y, u, v in pixels, y down as tecpiv's) and prints the seconds the correlation took.

Usage: python validate_peers.py A.tif B.tif WINDOWS OVERLAP_PERCENT OUT.csv
(WINDOWS comma-separated, one pass per window)."""

import sys

import numpy as np
from PIL import Image

from windef_common import run_windef


def main():
    a, b, windows, overlap, out = sys.argv[1:6]
    windows = [int(w) for w in windows.split(",")]
    overlaps = [int(round(w * float(overlap) / 100.0)) for w in windows]
    fa = np.asarray(Image.open(a), dtype=np.float64)
    fb = np.asarray(Image.open(b), dtype=np.float64)
    x, y, u, v, seconds = run_windef(fa, fb, windows, overlaps)
    np.savetxt(out, np.column_stack([x, y, u, v]), delimiter=",", header="x,y,u,v", comments="")
    print(seconds)


if __name__ == "__main__":
    main()
