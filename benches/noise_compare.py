"""Grain-scale decorrelation side by side: OpenPIV 0.26 `windef` and tecpiv on the same real
sand photo warped by a known smooth field plus a random grain-scale displacement.

Usage: python benches/noise_compare.py [--seeds 1,2] [--tecpiv PATH] [--flags "..."]...
       python benches/noise_compare.py --series [--flags "..."]...

Needs a Python with openpiv 0.26 and scipy, and a release build of tecpiv. Frame A is PIVlab's
Fuerteventura frame (tests/data, Rec. 709 luma rounded to 8 bits, as tecpiv's default grey);
frame B(p) = A(x) with x + d(x) + j(x) = p (fixed point), d the
smooth field of tests/integration/preprocess_texture.rs and j a Gaussian-correlated random
field: per component, standard deviation SIGMA and correlation exp(−r²/(2·LENGTH²)), made of
256 random Fourier modes (the model of `tecpiv synth --jitter`), sampled by cubic splines and
quantised to 8 bits. The truth is d alone. Both codes run final window 16, step 8 (passes
64 → 32 → 16 at 50 %; windef with its defaults between passes), and the RMS error is taken on
the vectors both codes place at the same position, 24 px or more inside the frame.

With --series: the real sand series of tests/data/sand_series (five consecutive pairs, no
truth), same passes; per code the roughness (mean distance of each vector to the median of its
eight neighbours) of the raw field, and for tecpiv the share of vectors its `--validate median`
rejects.
"""

import argparse
import json
import pathlib
import shlex
import subprocess
import tempfile
import time

import numpy as np

from windef_common import read_csv, run_windef

BORDER = 24.0
MODES = 256


def exact(x, y):
    tau = 2 * np.pi
    return (1.35 + 0.3 * np.sin(tau * (x + 0.5 * y) / 500.0),
            -0.85 + 0.25 * np.cos(tau * y / 400.0 + 0.3))


def jitter_field(w, h, sigma, length, seed):
    """Per pixel (u, v) of a random field with std `sigma` and Gaussian correlation `length`."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    out = []
    for _ in range(2):
        k = rng.normal(0.0, 1.0 / length, size=(MODES, 2))
        phase = rng.uniform(0.0, 2 * np.pi, size=MODES)
        f = np.zeros((h, w))
        for (kx, ky), p in zip(k, phase):
            f += np.cos(kx * xx + ky * yy + p)
        out.append(sigma * np.sqrt(2.0 / MODES) * f)
    return out


def warp(a, sigma, length, seed):
    from scipy import ndimage

    h, w = a.shape
    if sigma > 0:
        ju, jv = jitter_field(w, h, sigma, length, seed)
    else:
        ju = jv = np.zeros_like(a)
    py, px = np.mgrid[0:h, 0:w].astype(np.float64)
    x, y = px.copy(), py.copy()
    coeffs_u, coeffs_v = ndimage.spline_filter(ju), ndimage.spline_filter(jv)
    for _ in range(30):
        u, v = exact(x, y)
        at = np.array([y, x])
        u = u + ndimage.map_coordinates(coeffs_u, at, order=3, mode="nearest", prefilter=False)
        v = v + ndimage.map_coordinates(coeffs_v, at, order=3, mode="nearest", prefilter=False)
        x, y = px - u, py - v
    b = ndimage.map_coordinates(a, np.array([y, x]), order=3, mode="nearest")
    return np.clip(np.round(b), 0, 255)




def keyed(x, y, u, v, w, h):
    keep = ((np.minimum(x, y) >= BORDER) & (x <= w - 1 - BORDER) & (y <= h - 1 - BORDER))
    return {(round(2 * a), round(2 * b)): (a, b, c, d)
            for a, b, c, d in zip(x[keep], y[keep], u[keep], v[keep])}


def rms(field, common):
    e = []
    for k in common:
        x, y, u, v = field[k]
        eu, ev = exact(x, y)
        e.append((u - eu) ** 2 + (v - ev) ** 2 if np.isfinite(u) and np.isfinite(v) else np.inf)
    return float(np.sqrt(np.mean(e)))


def roughness(field):
    """Mean distance of each vector to the median of its 3×3 neighbours (itself left out)."""
    xs = sorted({k[0] for k in field})
    ys = sorted({k[1] for k in field})
    grid = np.full((len(ys), len(xs), 2), np.nan)
    ix, iy = {x: i for i, x in enumerate(xs)}, {y: i for i, y in enumerate(ys)}
    for (kx, ky), (_, _, u, v) in field.items():
        grid[iy[ky], ix[kx]] = (u, v)
    d = []
    for j in range(1, len(ys) - 1):
        for i in range(1, len(xs) - 1):
            nb = grid[j - 1:j + 2, i - 1:i + 2].reshape(9, 2)
            nb = np.delete(nb, 4, axis=0)
            m = np.nanmedian(nb, axis=0)
            d.append(np.hypot(*(grid[j, i] - m)))
    return float(np.nanmean(d))




def luma(path):
    from PIL import Image

    rgb = np.asarray(Image.open(path).convert("RGB"), dtype=np.float64)
    return np.round(rgb @ np.array([0.2126, 0.7152, 0.0722]))


def tecpiv_piv(tecpiv, fa, fb, out, flags):
    start = time.perf_counter()
    subprocess.run([tecpiv, "piv", str(fa), str(fb), "--passes", "64,32,16", "--overlap", "50",
                    "--backend", "cpu", "-o", str(out), *shlex.split(flags)], check=True,
                   capture_output=True)
    return time.perf_counter() - start


def series(args, runs):
    from PIL import Image

    here = pathlib.Path(__file__).resolve().parent.parent
    frames = sorted((here / "tests" / "data" / "sand_series").glob("*.jpeg"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        for i in range(len(frames) - 1):
            a, b = luma(frames[i]), luma(frames[i + 1])
            h, w = a.shape
            fa, fb = tmp / "a.png", tmp / "b.png"
            Image.fromarray(a.astype(np.uint8)).save(fa)
            Image.fromarray(b.astype(np.uint8)).save(fb)
            wx, wy, wu, wv, _ = run_windef(a, b, (64, 32, 16), (32, 16, 8))
            row = dict(pair=i, windef_rough=round(roughness(keyed(wx - 0.5, wy - 0.5, wu, wv, w, h)), 4))
            for j, flags in enumerate(runs):
                out = tmp / f"t{j}.csv"
                tecpiv_piv(args.tecpiv, fa, fb, out, flags)
                field = keyed(*read_csv(out, "x", "y", "u", "v"), w, h)
                row[f"t{j}_rough"] = round(roughness(field), 4)
                tecpiv_piv(args.tecpiv, fa, fb, out, flags + " --validate median")
                (status,) = read_csv(out, "status")
                row[f"t{j}_rejected_pct"] = round(100 * float(np.mean(status != 0)), 2)
            rows.append(row)
            print(json.dumps(row), flush=True)
    for key in rows[0]:
        if key != "pair":
            print(f"{key}: mean {np.mean([r[key] for r in rows]):.4f}, "
                  f"range {min(r[key] for r in rows)}–{max(r[key] for r in rows)}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--series", action="store_true")
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--cases", default="0:3,0.3:2,0.3:4,0.6:2,0.6:4")
    here = pathlib.Path(__file__).resolve().parent.parent
    ap.add_argument("--tecpiv", default=str(here / "target" / "release" / "tecpiv"))
    ap.add_argument("--flags", action="append", default=None,
                    help="extra tecpiv piv flags of one run (repeatable: one run each)")
    args = ap.parse_args()
    from openpiv import __version__ as openpiv_version
    from PIL import Image

    runs = args.flags or [""]
    if args.series:
        return series(args, runs)
    photo = here / "tests" / "data" / "Fuerteventura_000000.jpeg"
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        a = luma(photo)
        h, w = a.shape
        for case in args.cases.split(","):
            sigma, length = (float(t) for t in case.split(":"))
            for seed in [int(s) for s in args.seeds.split(",")]:
                b = warp(a, sigma, length, seed)
                fa_path, fb_path = tmp / "a.png", tmp / "b.png"
                Image.fromarray(a.astype(np.uint8)).save(fa_path)
                Image.fromarray(b.astype(np.uint8)).save(fb_path)
                wx, wy, wu, wv, ws = run_windef(a, b, (64, 32, 16), (32, 16, 8))
                # windef places the vector of pixels 0..15 at 8, their centre is 7.5.
                wf = keyed(wx - 0.5, wy - 0.5, wu, wv, w, h)
                row = dict(sigma=sigma, length=length, seed=seed, windef_s=round(ws, 2))
                tf = {}
                for i, flags in enumerate(runs):
                    out = tmp / f"t{i}.csv"
                    row[f"t{i}_s"] = round(tecpiv_piv(args.tecpiv, fa_path, fb_path, out, flags), 2)
                    tf[i] = keyed(*read_csv(out, "x", "y", "u", "v"), w, h)
                common = set(wf)
                for f in tf.values():
                    common &= set(f)
                row["vectors"] = len(common)
                row["windef_rms"] = round(rms(wf, common), 4)
                row["windef_rough"] = round(roughness(wf), 4)
                for i, f in tf.items():
                    row[f"t{i}_rms"] = round(rms(f, common), 4)
                    row[f"t{i}_rough"] = round(roughness(f), 4)
                results.append(row)
                print(json.dumps(row), flush=True)
    print(f"openpiv {openpiv_version}; tecpiv runs: " + "; ".join(
        f"t{i} = '{f}'" for i, f in enumerate(runs)))
    for case in args.cases.split(","):
        sigma, length = (float(t) for t in case.split(":"))
        rows = [r for r in results if r["sigma"] == sigma and r["length"] == length]
        line = f"jitter {sigma} px, length {length} px: windef {np.mean([r['windef_rms'] for r in rows]):.4f}"
        for i in range(len(runs)):
            t = np.mean([r[f"t{i}_rms"] for r in rows])
            line += f"; t{i} {t:.4f} ({t / np.mean([r['windef_rms'] for r in rows]):.2f}×)"
        print(line)


if __name__ == "__main__":
    main()
