"""tecpiv.piv against openpiv.pyprocess.extended_search_area_piv in one process, same arrays.

A 1024² synthetic pair (tecpiv.synth, uniform flow u = 2.3, v = -1.4 px, non-integer and
different in u and v; and a Rankine vortex) correlated with 32-px windows every 16 px, one
pass, Gaussian peak fit, no validation; the median of REPEATS wall-clock times of each (after
a warm-up call) and the RMS error against the exact field at the vector positions (interior
vectors: windows whose centre is at least a window from the edge). Needs openpiv (with
openpiv-rust for its Rust backend). Run: python python/benches/vs_openpiv.py
"""

import time

import numpy as np
from openpiv import pyprocess

import tecpiv

REPEATS = 5
W, OVERLAP = 32, 16


def median_time(f):
    f()
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), out


def rms(u, v, exact_u, exact_v, keep):
    err = np.hypot(u - exact_u, v - exact_v)[keep]
    return float(np.sqrt(np.nanmean(err**2)))


def main():
    print(f"openpiv rust backend: {pyprocess.HAS_RUST}")
    for flow in [dict(flow="uniform", u=2.3, v=-1.4), dict(flow="rankine", max_displacement=4.3)]:
        a, b, _ = tecpiv.synth(size=(1024, 1024), seed=11, **flow)
        # 63 windows fit 1024 px exactly, so the exact field's grid is OpenPIV's windows.
        _, _, exact = tecpiv.synth(size=(1024, 1024), seed=11, window=W, step=W - OVERLAP,
                                   **flow)
        x, y = np.meshgrid(exact.x.values, exact.y.values)
        keep = (x >= W) & (x <= 1024 - W) & (y >= W) & (y <= 1024 - W)
        fa, fb = a.astype(np.int32), b.astype(np.int32)
        t_o, (uo, vo, _) = median_time(lambda: pyprocess.extended_search_area_piv(
            fa, fb, W, OVERLAP, sig2noise_method="peak2peak", backend="auto"))
        t_t, (ut, vt, _) = median_time(lambda: tecpiv.extended_search_area_piv(
            a, b, W, OVERLAP, sig2noise_method="peak2peak", backend="cpu"))
        t_p, ds = median_time(
            lambda: tecpiv.piv(a, b, window=W, step=W - OVERLAP, backend="cpu"))
        tu, tv = exact.u.values, exact.v.values
        assert uo.shape == ut.shape == tu.shape, (uo.shape, ut.shape, tu.shape)
        print(f"{flow['flow']}: openpiv {t_o:.3f} s, rms {rms(uo, vo, tu, tv, keep):.4f} px | "
              f"tecpiv shim {t_t:.3f} s, rms {rms(ut, vt, tu, tv, keep):.4f} px | "
              f"tecpiv.piv {t_p:.3f} s ({ds.sizes['x']}×{ds.sizes['y']}) | "
              f"speed-up {t_o / t_t:.1f}×")


if __name__ == "__main__":
    main()
