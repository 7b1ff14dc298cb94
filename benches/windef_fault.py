"""A fault and narrow shear zones side by side: OpenPIV 0.26 `windef` and tecpiv on the same
images, passes 64 → 32 → 32 at 75 % overlap (final window 32, step 8).

Usage: python benches/windef_fault.py [--size 1024] [--tecpiv PATH]

Needs a Python with openpiv 0.26 and a release build of tecpiv (`cargo build --release`). The
images come from `tecpiv synth` with the seeds of `cargo bench --bench sharp` (the same frames):
a fault with a 3-px step (trace at x = size/2 + 0.3, seed 1) and erf shear zones of 3 px
offset, 8…256 px wide (seed 2). For each code, the along-strike mean profile (mean v of each
column of vectors whose centres lie 47 px or more inside the image): the step's overshoot on
either side (% of the jump) and 10–90 % rise, and each zone's peak dv/dx by central
differences against the exact peak. windef runs its defaults (symmetric deformation, spline
order 3, validation and replacement between passes); tecpiv `tecpiv piv --passes 64,32,32
--overlap 75` with its defaults.
"""

import argparse
import math
import pathlib
import subprocess
import tempfile

import numpy as np

from windef_common import read_csv, run_windef

BORDER = 47.0
JUMP = 3.0
ERFINV_095 = 1.3859038243496777




def profile(x, y, v, size):
    keep = (np.minimum(x, y) >= BORDER) & (np.maximum(x, y) <= size - 1 - BORDER) & np.isfinite(v)
    xs = np.unique(x[keep])
    return xs, np.array([v[keep & (x == c)].mean() for c in xs])


def step_response(xs, p, centre):
    t = p / JUMP
    below = max(0.0, -t[xs < centre].min())
    above = max(0.0, t[xs >= centre].max() - 1.0)

    def crossing(level):
        best = None
        for i in range(len(xs) - 1):
            a, b = t[i] - level, t[i + 1] - level
            if a * b <= 0 and a != b:
                c = xs[i] + (xs[i + 1] - xs[i]) * a / (a - b)
                if best is None or abs(c - centre) < abs(best - centre):
                    best = c
        return best

    lo, hi = crossing(0.1), crossing(0.9)
    rise = abs(hi - lo) if lo is not None and hi is not None else math.inf
    return below, above, rise


def peak_strain(xs, p):
    return max((p[i + 2] - p[i]) / (xs[i + 2] - xs[i]) for i in range(len(xs) - 2))




def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    here = pathlib.Path(__file__).resolve().parent.parent
    ap.add_argument("--tecpiv", default=str(here / "target" / "release" / "tecpiv"))
    args = ap.parse_args()
    from openpiv import __version__ as openpiv_version
    from PIL import Image

    size = args.size
    centre = size / 2 + 0.3
    cases = [("fault", None)] + [("shear", w) for w in (8, 16, 32, 64, 128, 256)]
    print(f"{size}², passes 64 → 32 → 32 at 75 %, openpiv {openpiv_version}")
    with tempfile.TemporaryDirectory() as tmp:
        for kind, width in cases:
            d = pathlib.Path(tmp) / f"{kind}{width or ''}"
            flow = ["--flow", kind, "--v-left", "0", "--v-right", str(JUMP),
                    "--centre", f"{centre},{size / 2}", "--seed", "1" if width is None else "2"]
            if width is not None:
                flow += ["--zone-width", str(width)]
            subprocess.run([args.tecpiv, "synth", "--size", f"{size}x{size}", *flow, "-o", str(d)],
                           check=True, capture_output=True)
            a, b = d / "frame_0000.tif", d / "frame_0001.tif"
            out = d / "tecpiv.csv"
            subprocess.run([args.tecpiv, "piv", str(a), str(b), "--passes", "64,32,32",
                            "--overlap", "75", "--backend", "cpu", "-o", str(out)],
                           check=True, capture_output=True)
            tecpiv = profile(*read_csv(out, "x", "y", "v"), size)
            fa = np.asarray(Image.open(a), dtype=np.float64)
            fb = np.asarray(Image.open(b), dtype=np.float64)
            wx, wy, _, wv, _ = run_windef(fa, fb, (64, 32, 32), (48, 24, 24))
            windef = profile(wx, wy, wv, size)
            if width is None:
                for name, (xs, p) in (("tecpiv", tecpiv), ("windef", windef)):
                    lo, hi, rise = step_response(xs, p, centre)
                    print(f"  fault, {name}: overshoot {100 * lo:.2f} % / {100 * hi:.2f} % of "
                          f"the jump, 10–90 % rise {rise:.1f} px")
            else:
                s = width / (2 * ERFINV_095)
                exact = JUMP / (s * math.sqrt(math.pi))
                t, w = peak_strain(*tecpiv), peak_strain(*windef)
                print(f"  zone {width} px: exact peak {exact:.4f}; tecpiv {t:.4f} "
                      f"({100 * (t / exact - 1):+.1f} %), windef {w:.4f} ({100 * (w / exact - 1):+.1f} %)")


if __name__ == "__main__":
    main()
