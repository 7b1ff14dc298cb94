"""Multi-pass window deformation side by side: OpenPIV 0.26 `windef` and tecpiv on the same
Rankine-vortex images, with the same passes (128 → 64 → 32, 50 % overlap), RMS error of both
against the exact vortex at each one's own vector positions.

Usage: python benches/windef_compare.py [--size 1024] [--seeds 1,2,3] [--tecpiv PATH]
       python benches/windef_compare.py --cases 512:128:5,1024:256:5,1024:384:3,2048:700:6 \
           [--runs b:coarse,b:coarse:none:bspline] [--seeds 1,2]

`--cases` gives vortices as SIZE:RADIUS:PEAK (px, px, px at the radius) instead of the
DESIGN §5 one at `--size`; `--runs` picks tecpiv's runs as DEFORM:PREDICTORS[:WINDOW_WEIGHT[:INTERP]].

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
TECPIV_RUNS = ("b:coarse", "b:overlapped", "symmetric:coarse", "symmetric:overlapped")


def rankine(x, y, size, radius=None, vmax=5.0):
    """Displacement of tecpiv's Rankine vortex (counter-clockwise on screen, y down)."""
    c = size / 2.0
    radius = size / 4.0 if radius is None else radius
    dx, dy = x - c, y - c
    r = np.hypot(dx, dy)
    safe = np.where(r > 0, r, 1.0)
    speed = np.where(r <= radius, vmax * r / radius, vmax * radius / safe)
    return speed * dy / safe, -speed * dx / safe




def rms(x, y, u, v, size, radius=None, vmax=5.0):
    keep = (
        (np.minimum(x, y) >= BORDER)
        & (np.maximum(x, y) <= size - 1 - BORDER)
        & np.isfinite(u)
        & np.isfinite(v)
    )
    eu, ev = rankine(x[keep], y[keep], size, radius, vmax)
    err = np.sqrt(np.mean((u[keep] - eu) ** 2 + (v[keep] - ev) ** 2))
    return float(err), int(keep.sum())




def run_name(run):
    return "tecpiv_" + run.replace(":", "_")


def compare_case(args, tmp, size, radius, vmax, seed, runs):
    """One vortex and seed: every tecpiv run and windef on the same frames."""
    d = pathlib.Path(tmp) / f"s{size}_r{radius}_v{vmax}_seed{seed}"
    subprocess.run(
        [args.tecpiv, "synth", "--flow", "rankine", "--size", f"{size}x{size}",
         "--centre", f"{size / 2},{size / 2}", "--radius", str(radius),
         "--max-displacement", str(vmax), "--seed", str(seed), "--window", "32",
         "--step", "16", "-o", str(d)],
        check=True, capture_output=True,
    )
    # The analytic vortex is the one tecpiv rendered.
    ex, ey, eu, ev, _ = read_csv(d / "exact.csv", "x", "y", "u", "v", "status")
    au, av = rankine(ex, ey, size, radius, vmax)
    worst = max(np.abs(au - eu).max(), np.abs(av - ev).max())
    if worst > 1e-4:
        sys.exit(f"analytic vortex differs from tecpiv's exact field by {worst} px")

    from PIL import Image

    a, b = d / "frame_0000.tif", d / "frame_0001.tif"
    row = dict(size=size, radius=radius, vmax=vmax, seed=seed)
    for run in runs:
        deform, predictors, *rest = run.split(":")
        name = run_name(run)
        out = d / f"{name}.csv"
        extra = []
        for flag, value in zip(("--window-weight", "--interp"), rest):
            extra += [flag, value]
        start = time.perf_counter()
        subprocess.run(
            [args.tecpiv, "piv", str(a), str(b), "--passes", "128,64,32", "--overlap",
             "50", "--deform", deform, "--predictors", predictors, "--backend", "cpu",
             "-o", str(out), *extra],
            check=True, capture_output=True,
        )
        row[f"{name}_s"] = time.perf_counter() - start
        tx, ty, tu, tv, _ = read_csv(out, "x", "y", "u", "v", "status")
        row[f"{name}_rms"], row["tecpiv_vectors"] = rms(tx, ty, tu, tv, size, radius, vmax)

    fa = np.asarray(Image.open(a), dtype=np.float64)
    fb = np.asarray(Image.open(b), dtype=np.float64)
    wx, wy, wu, wv, w_seconds = run_windef(fa, fb, (128, 64, 32), (64, 32, 16))
    w_rms, w_n = rms(wx, wy, wu, wv, size, radius, vmax)
    row.update(windef_rms=w_rms, windef_vectors=w_n, windef_s=w_seconds)
    print(json.dumps(row), flush=True)
    return row


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--cases", default=None)
    ap.add_argument("--runs", default=",".join(TECPIV_RUNS))
    ap.add_argument("--seeds", default="1,2,3")
    here = pathlib.Path(__file__).resolve().parent.parent
    ap.add_argument("--tecpiv", default=str(here / "target" / "release" / "tecpiv"))
    args = ap.parse_args()
    from openpiv import __version__ as openpiv_version

    if args.cases:
        cases = [tuple(float(v) for v in c.split(":")) for c in args.cases.split(",")]
        cases = [(int(s), r, v) for s, r, v in cases]
    else:
        cases = [(args.size, args.size / 4.0, 5.0)]
    runs = args.runs.split(",")
    seeds = [int(s) for s in args.seeds.split(",")]
    print(f"passes 128→64→32 (50 % overlap), seeds {seeds}, openpiv {openpiv_version}; "
          "mean RMS error against the exact vortex (px), tecpiv / windef:")
    print("| vortex | windef (symmetric, spline 3) | "
          + " | ".join(f"tecpiv {r}" for r in runs) + " |")
    print("|---" * (2 + len(runs)) + "|")
    with tempfile.TemporaryDirectory() as tmp:
        for size, radius, vmax in cases:
            rows = [compare_case(args, tmp, size, radius, vmax, seed, runs) for seed in seeds]
            w = np.mean([r["windef_rms"] for r in rows])
            cells = []
            for run in runs:
                t = np.mean([r[f"{run_name(run)}_rms"] for r in rows])
                cells.append(f"{t:.4f} ({t / w:.2f}×)")
            print(f"| {size}², r = {radius:g}, {vmax:g} px | {w:.4f} | " + " | ".join(cells)
                  + " |", flush=True)


if __name__ == "__main__":
    main()
