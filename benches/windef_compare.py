"""Multi-pass window deformation side by side: OpenPIV 0.26 `windef` and tecpiv on the same
Rankine-vortex images, with the same passes (128 → 64 → 32, 50 % overlap), RMS error of both
against the exact vortex at each one's own vector positions.

Usage: python benches/windef_compare.py [--size 1024] [--seeds 1,2,3] [--tecpiv PATH]

Needs a Python with openpiv 0.26 (e.g. /work/venv-peers/bin/python) and a release build of
tecpiv (`cargo build --release`). The images come from `tecpiv synth` (DESIGN.md §5 at reduced
size: radius = size / 4, 5 px at most, centre in the middle); the truth is the analytic vortex,
checked first against the exact field `tecpiv synth` writes. Vectors whose centre lies within
47 px of an edge (one final window and a half) are left out for both codes. windef runs its
default deformation (symmetric, cubic spline order 3) with its default validation and
replacement between passes; tecpiv runs `tecpiv piv --passes 128,64,32 --overlap 50` with its
defaults (deformation of frame B, B-spline, normalised median test and replacement, coarse
predictors: 128 and 64 without overlap, 32 once without overlap, then 32 at 50 %), and with
`--predictors overlapped` (every pass at 50 %, as windef) and `--deform symmetric`.
"""

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

from windef_common import read_csv, run_windef

BORDER = 47.0
TECPIV_RUNS = (("b", "coarse"), ("b", "overlapped"), ("symmetric", "coarse"),
               ("symmetric", "overlapped"))


def rankine(x, y, size):
    """Displacement of tecpiv's Rankine vortex (counter-clockwise on screen, y down)."""
    c, radius, vmax = size / 2.0, size / 4.0, 5.0
    dx, dy = x - c, y - c
    r = np.hypot(dx, dy)
    safe = np.where(r > 0, r, 1.0)
    speed = np.where(r <= radius, vmax * r / radius, vmax * radius / safe)
    return speed * dy / safe, -speed * dx / safe




def rms(x, y, u, v, size):
    keep = (
        (np.minimum(x, y) >= BORDER)
        & (np.maximum(x, y) <= size - 1 - BORDER)
        & np.isfinite(u)
        & np.isfinite(v)
    )
    eu, ev = rankine(x[keep], y[keep], size)
    err = np.sqrt(np.mean((u[keep] - eu) ** 2 + (v[keep] - ev) ** 2))
    return float(err), int(keep.sum())




def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--seeds", default="1,2,3")
    here = pathlib.Path(__file__).resolve().parent.parent
    ap.add_argument("--tecpiv", default=str(here / "target" / "release" / "tecpiv"))
    args = ap.parse_args()
    from openpiv import __version__ as openpiv_version
    from PIL import Image

    size = args.size
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in [int(s) for s in args.seeds.split(",")]:
            d = pathlib.Path(tmp) / f"seed{seed}"
            subprocess.run(
                [args.tecpiv, "synth", "--flow", "rankine", "--size", f"{size}x{size}",
                 "--centre", f"{size / 2},{size / 2}", "--radius", str(size / 4),
                 "--max-displacement", "5", "--seed", str(seed), "--window", "32",
                 "--step", "16", "-o", str(d)],
                check=True, capture_output=True,
            )
            # The analytic vortex is the one tecpiv rendered.
            ex, ey, eu, ev, _ = read_csv(d / "exact.csv", "x", "y", "u", "v", "status")
            au, av = rankine(ex, ey, size)
            worst = max(np.abs(au - eu).max(), np.abs(av - ev).max())
            if worst > 1e-4:
                sys.exit(f"analytic vortex differs from tecpiv's exact field by {worst} px")

            a, b = d / "frame_0000.tif", d / "frame_0001.tif"
            row = dict(seed=seed)
            for deform, predictors in TECPIV_RUNS:
                name = f"tecpiv_{deform}_{predictors}"
                out = d / f"{name}.csv"
                start = time.perf_counter()
                subprocess.run(
                    [args.tecpiv, "piv", str(a), str(b), "--passes", "128,64,32", "--overlap",
                     "50", "--deform", deform, "--predictors", predictors, "--backend", "cpu",
                     "-o", str(out)],
                    check=True, capture_output=True,
                )
                row[f"{name}_s"] = time.perf_counter() - start
                tx, ty, tu, tv, _ = read_csv(out, "x", "y", "u", "v", "status")
                row[f"{name}_rms"], row["tecpiv_vectors"] = rms(tx, ty, tu, tv, size)

            fa = np.asarray(Image.open(a), dtype=np.float64)
            fb = np.asarray(Image.open(b), dtype=np.float64)
            wx, wy, wu, wv, w_seconds = run_windef(fa, fb, (128, 64, 32), (64, 32, 16))
            w_rms, w_n = rms(wx, wy, wu, wv, size)
            row.update(windef_rms=w_rms, windef_vectors=w_n, windef_s=w_seconds)
            results.append(row)
            print(json.dumps(row))
    w = np.mean([r["windef_rms"] for r in results])
    print(f"Rankine {size}², passes 128→64→32 (50 % overlap), {len(results)} seeds, "
          f"openpiv {openpiv_version}; mean RMS error against the exact vortex:")
    print(f"  windef (symmetric, spline order 3): {w:.4f} px")
    for deform, predictors in TECPIV_RUNS:
        t = np.mean([r[f"tecpiv_{deform}_{predictors}_rms"] for r in results])
        verdict = "no higher than" if t <= w else "HIGHER than"
        print(f"  tecpiv --deform {deform} --predictors {predictors}: {t:.4f} px, "
              f"{t / w:.2f}× windef ({verdict} windef)")

if __name__ == "__main__":
    main()
