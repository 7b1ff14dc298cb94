"""A drop-in for ``openpiv.pyprocess.extended_search_area_piv`` that correlates with tecpiv.

``from tecpiv import extended_search_area_piv`` switches an OpenPIV script over. The
conventions are OpenPIV's (0.26), which for a single pass agree with tecpiv's:

* arrays of shape ``pyprocess.get_field_shape(frame_a.shape, search_area_size, overlap)``,
  row 0 at the top of the image;
* windows laid as OpenPIV lays its search areas: from pixel (0, 0), ``search_area_size -
  overlap`` apart, each interrogation window centred in its search area, so the centres are
  those of ``pyprocess.get_coordinates(frame_a.shape, search_area_size, overlap,
  center_on_field=False)``;
* ``u`` positive to the right and ``v`` positive **downwards** (image coordinates), in
  pixels per ``dt``; ``openpiv.tools.transform_coordinates`` turns them to y up as for
  OpenPIV's own output.

Where they differ: a search area larger than the window is searched by correlating the
window twice, the second time with frame B's window shifted by the first estimate (tecpiv's
``window_offset``), rather than by a masked larger window; ``sig2noise_method="peak2peak"``
gives tecpiv's first-to-second peak ratio (as OpenPIV's), ``"peak2mean"`` (OpenPIV's default)
tecpiv's (max - mean) / std of the correlation plane, a differently normalised measure whose
thresholds must be chosen anew; windows without a correlation peak are NaN.
"""

from __future__ import annotations

from typing import Any, Optional, Tuple, Union

import numpy as np

Size = Union[int, Tuple[int, int]]

_SUBPIXEL = {"gaussian": "gauss3"}
_SIG2NOISE = {"peak2peak": "peak_ratio", "peak2mean": "snr"}


def _pair(value: Size) -> Tuple[int, int]:
    """OpenPIV's (rows, columns) order."""
    return (value, value) if isinstance(value, (int, np.integer)) else tuple(value)


def extended_search_area_piv(
    frame_a: np.ndarray,
    frame_b: np.ndarray,
    window_size: Size,
    overlap: Size = 0,
    dt: float = 1.0,
    search_area_size: Optional[Size] = None,
    correlation_method: str = "circular",
    subpixel_method: str = "gaussian",
    sig2noise_method: Optional[str] = "peak2mean",
    width: int = 2,
    normalized_correlation: bool = False,
    use_vectorized: bool = False,
    **options: Any,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(u, v, sig2noise)`` as OpenPIV's function returns them (see the module notes).

    ``normalized_correlation`` and ``use_vectorized`` are accepted and have no effect
    (tecpiv normalises every window); further keywords go to :func:`tecpiv.piv`
    (``backend="cpu"``, ``threads=…``).
    """
    from . import piv

    window = _pair(window_size)
    search = window if search_area_size is None else _pair(search_area_size)
    over = _pair(overlap)
    if any(o >= s for o, s in zip(over, search)):
        raise ValueError("Overlap has to be smaller than the search_area_size")
    if any(s < w for s, w in zip(search, window)):
        raise ValueError("Search size cannot be smaller than the window_size")
    if subpixel_method not in _SUBPIXEL:
        raise ValueError(
            f"subpixel_method {subpixel_method!r}: tecpiv fits the peak with a Gaussian "
            "('gaussian') only"
        )
    if sig2noise_method is not None and sig2noise_method not in _SIG2NOISE:
        raise ValueError(f"sig2noise_method {sig2noise_method!r}: give 'peak2peak', "
                         "'peak2mean' or None")
    if correlation_method not in ("circular", "linear"):
        raise ValueError(f"correlation_method {correlation_method!r}: 'circular' or 'linear'")
    shape = np.asarray(frame_a).shape[:2]
    steps = [s - o for s, o in zip(search, over)]
    rows, cols = [(n - s) // st + 1 for n, s, st in zip(shape, search, steps)]
    if rows < 1 or cols < 1:
        raise ValueError("window size cannot be larger than the image")
    # The region the windows cover, as OpenPIV places them; tecpiv centres its grid in it.
    pad = [(s - w) // 2 for s, w in zip(search, window)]
    x0, y0 = pad[1], pad[0]
    roi = (x0, y0, x0 + (cols - 1) * steps[1] + window[1],
           y0 + (rows - 1) * steps[0] + window[0])
    ds = piv(
        frame_a,
        frame_b,
        window=(window[1], window[0]),
        step=(steps[1], steps[0]),
        roi=roi,
        subpixel=_SUBPIXEL[subpixel_method],
        peak_exclusion=width,
        window_offset=search != window,
        linear=correlation_method == "linear",
        **options,
    )
    u = ds.u.values.astype(np.float64) / dt
    v = ds.v.values.astype(np.float64) / dt
    if sig2noise_method is None:
        s2n = np.full_like(u, np.nan)
    else:
        s2n = ds[_SIG2NOISE[sig2noise_method]].values.astype(np.float64)
    return u, v, s2n
