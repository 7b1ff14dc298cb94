"""What the side-by-side bench scripts share: tecpiv's CSV output and OpenPIV windef's
multi-pass run in memory (never needed by the tests)."""

import csv
import time

import numpy as np


def read_csv(path, *columns):
    """The named columns of a tecpiv CSV field, as float arrays."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return tuple(np.array([float(r[k]) for r in rows]) for k in columns)


def run_windef(frame_a, frame_b, windows, overlaps):
    """OpenPIV windef's multi-pass (one pass per window) with its default validation and
    replacement: flattened x, y, u, v (NaN where masked) and the seconds it took."""
    from openpiv import filters, validation, windef
    from openpiv.settings import PIVSettings

    s = PIVSettings()
    s.windowsizes = tuple(windows)
    s.overlap = tuple(overlaps)
    s.num_iterations = len(windows)
    start = time.perf_counter()
    # The steps of windef.process_image_pair, in memory and without its file output.
    x, y, u, v, s2n = windef.first_pass(frame_a, frame_b, s)
    u = np.ma.masked_array(u, mask=np.zeros_like(u, dtype=bool))
    v = np.ma.masked_array(v, mask=np.zeros_like(v, dtype=bool))
    flags = validation.typical_validation(u, v, s2n, s)
    u, v = filters.replace_outliers(
        u,
        v,
        flags,
        method=s.filter_method,
        max_iter=s.max_filter_iteration,
        kernel_size=s.filter_kernel_size,
    )
    for i in range(1, s.num_iterations):
        x, y, u, v, _, flags = windef.multipass_img_deform(frame_a, frame_b, i, x, y, u, v, s)
    seconds = time.perf_counter() - start
    u, v = np.ma.filled(u, np.nan), np.ma.filled(v, np.nan)
    return x.ravel(), y.ravel(), u.ravel(), v.ravel(), seconds
