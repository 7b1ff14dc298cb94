"""A peer PIV code on one pair for `tecpiv validate --peers PYTHON`: writes the vectors as CSV
(x, y, u, v in pixels, y down, pixel centres at whole coordinates as tecpiv's) and prints the
seconds the correlation took.

Usage: python validate_peers.py windef|fluidimage A.tif B.tif WINDOWS OVERLAP_PERCENT OUT.csv
(WINDOWS comma-separated, one pass per window).

windef: OpenPIV's multi-pass with image deformation (`windef_common.run_windef`).
fluidimage: fluidimage's multi-pass (`WorkPIV`), each pass's window the previous one's divided
by the ratio of the windows, its default correlation (FFTW), sub-pixel fit (2-D Gaussian) and
fix of false vectors, and the final field interpolated on the last pass's grid linearly
(`use_tps = False`: the thin-plate spline is its option for sparse fields).
"""

import sys

import numpy as np
from PIL import Image

from windef_common import run_windef


def run_fluidimage(frame_a, frame_b, windows, overlap_percent):
    """fluidimage's multi-pass with `windows` at `overlap_percent`: flattened x, y, u, v (NaN
    where it has no vector) and the seconds it took."""
    import time

    from fluidimage.works.piv import WorkPIV

    p = WorkPIV.create_default_params()
    p.piv0.shape_crop_im0 = windows[0]
    p.piv0.grid.overlap = overlap_percent / 100.0
    p.multipass.number = len(windows)
    if len(windows) > 1:
        zoom = [windows[i - 1] / windows[i] for i in range(1, len(windows))]
        if any(z != int(z) for z in zoom):
            raise SystemExit(f"fluidimage: windows {windows} are not whole ratios of each other")
        p.multipass.coeff_zoom = [int(z) for z in zoom]
    p.multipass.use_tps = False
    work = WorkPIV(params=p)
    start = time.perf_counter()
    result = work.calcul(
        {"arrays": (frame_a.astype(np.float32), frame_b.astype(np.float32)), "names": ["a", "b"]}
    )
    seconds = time.perf_counter() - start
    last = result.passes[-1]
    # A window of n px at index i spans [i - n//2, i - n//2 + n): its centre is at
    # i - n//2 + (n - 1)/2 in pixel-centre coordinates.
    n = windows[-1]
    shift = (n - 1) / 2.0 - n // 2
    x = np.asarray(last.ixvecs_final, dtype=np.float64) + shift
    y = np.asarray(last.iyvecs_final, dtype=np.float64) + shift
    u = np.asarray(last.deltaxs_final, dtype=np.float64)
    v = np.asarray(last.deltays_final, dtype=np.float64)
    return x.ravel(), y.ravel(), u.ravel(), v.ravel(), seconds


def main():
    tool, a, b, windows, overlap, out = sys.argv[1:7]
    windows = [int(w) for w in windows.split(",")]
    fa = np.asarray(Image.open(a), dtype=np.float64)
    fb = np.asarray(Image.open(b), dtype=np.float64)
    if tool == "windef":
        overlaps = [int(round(w * float(overlap) / 100.0)) for w in windows]
        x, y, u, v, seconds = run_windef(fa, fb, windows, overlaps)
    elif tool == "fluidimage":
        x, y, u, v, seconds = run_fluidimage(fa, fb, windows, float(overlap))
    else:
        raise SystemExit(f"unknown peer {tool!r} (windef or fluidimage)")
    np.savetxt(out, np.column_stack([x, y, u, v]), delimiter=",", header="x,y,u,v", comments="")
    print(seconds)


if __name__ == "__main__":
    main()
