"""Runs a peer PIV code on an image pair with tecpiv's benchmark settings; prints one JSON line.

Usage: python peers.py openpiv|fluidimage A.tif B.tif WINDOW STEP CASE

Used by `cargo bench --bench correlation` when TECPIV_PEERS_PYTHON names a Python that has
`openpiv[rust]` 0.26 and/or `fluidimage` 0.5. Times the correlation only (images already in
memory), median of repeats; peak memory is this process's maximum resident set size.
"""

import json
import resource
import sys
import time

import numpy as np


def read(path):
    from PIL import Image

    return np.asarray(Image.open(path), dtype=np.float64)


def openpiv_runner(window, step):
    from openpiv import pyprocess

    def run(a, b):
        u, v, s2n = pyprocess.extended_search_area_piv(
            a.astype(np.int32),
            b.astype(np.int32),
            window_size=window,
            overlap=window - step,
            search_area_size=window,
            correlation_method="circular",
            subpixel_method="gaussian",
            sig2noise_method="peak2peak",
            backend="rust",
        )
        return u.size

    return run


def fluidimage_runner(window, step):
    from fluidimage.works.piv import WorkPIV

    params = WorkPIV.create_default_params()
    params.piv0.shape_crop_im0 = window
    params.piv0.grid.overlap = 1.0 - step / window
    params.multipass.number = 1
    params.multipass.use_tps = False
    work = WorkPIV(params=params)

    def run(a, b):
        result = work.calcul_from_arrays(a.astype(np.float32), b.astype(np.float32))
        piv = getattr(result, "piv0", result)
        return len(piv.deltaxs)

    return run


def main():
    tool, path_a, path_b, window, step, case = sys.argv[1:7]
    window, step = int(window), int(step)
    a, b = read(path_a), read(path_b)
    run = {"openpiv": openpiv_runner, "fluidimage": fluidimage_runner}[tool](window, step)
    times = []
    vectors = 0
    for _ in range(3 if a.size > 4e6 else 5):
        t = time.perf_counter()
        vectors = run(a, b)
        times.append(time.perf_counter() - t)
    times.sort()
    s = times[len(times) // 2]
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    name = "openpiv-rust" if tool == "openpiv" else tool
    print(json.dumps({"tool": name, "case": case, "vectors": vectors, "seconds": round(s, 4),
                      "vectors_per_s": round(vectors / s), "peak_mb": round(peak_mb)}))


if __name__ == "__main__":
    main()
