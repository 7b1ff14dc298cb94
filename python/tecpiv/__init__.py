"""tecpiv from Python: PIV of numpy arrays or image files, fields as xarray Datasets.

Every function runs tecpiv's own code (the compiled ``tecpiv._tecpiv`` module): keyword
arguments are the command line's flags, ``foo_bar=value`` meaning ``--foo-bar value``
(``True`` a bare switch, ``False``/``None`` left out, sequences joined by commas, a pair of
sizes ``(64, 32)`` as ``64x32``), parsed and checked by the same definitions as ``tecpiv piv``,
``tecpiv synth`` and ``tecpiv run``. Fields come back in the layout of tecpiv's NetCDF files
(dims ``y, x``; ``u``, ``v``, ``chc``, ``status``, ``snr``, … with ``units``; the settings, the
engine and the grid as attributes), decoded as ``xarray.open_dataset`` decodes the file.

Conventions: pixel (row i, column j) has its centre at x = j, y = i; x grows right, y grows
down; (u, v) is the displacement from frame A to frame B in pixels, v positive downwards.
The GIL is released while tecpiv works, so threads correlate in parallel. Bad settings raise
``ValueError``, unreadable files ``OSError``, each with tecpiv's message.
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import xarray as xr

from . import _tecpiv
from .openpiv import extended_search_area_piv

__version__: str = _tecpiv.__version__

__all__ = [
    "__version__",
    "piv",
    "synth",
    "open_series",
    "run",
    "derivatives",
    "to_pivpy",
    "extended_search_area_piv",
]

Frame = Union[str, "os.PathLike[str]", np.ndarray]

#: numpy types a frame may have; values are taken in their own scale, as the image reader
#: takes an 8- or 16-bit file.
FRAME_DTYPES = (np.uint8, np.uint16, np.float32, np.float64)

#: Keywords whose pair of values is a size (``WxH``) rather than a list.
_SIZE_KEYWORDS = {"window", "step", "size"}


def _flag_value(name: str, value: Any) -> str:
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    if isinstance(value, (list, tuple)):
        sep = "x" if name in _SIZE_KEYWORDS and len(value) == 2 else ","
        return sep.join(_flag_value(name, v) for v in value)
    return str(value)


def _flags(options: Dict[str, Any]) -> List[str]:
    """Keyword arguments as the command line's flags."""
    argv: List[str] = []
    for name, value in options.items():
        if value is None or value is False:
            continue
        flag = "--" + name.replace("_", "-")
        if value is True:
            argv.append(flag)
        else:
            # One token, so that values such as "-1.4" are never read as flags.
            argv.append(f"{flag}={_flag_value(name, value)}")
    return argv


def _frame(frame: Frame, name: str):
    """A path as a string, or an array as (float32 bytes, width, height, channels)."""
    if isinstance(frame, (str, os.PathLike)):
        return os.fspath(frame)
    array = np.asarray(frame)
    if array.dtype.type not in FRAME_DTYPES:
        raise TypeError(
            f"{name}: arrays of {array.dtype} are not frames; give uint8, uint16, "
            "float32 or float64"
        )
    if array.ndim == 2:
        channels = 1
    elif array.ndim == 3 and array.shape[2] in (1, 3, 4):
        channels = array.shape[2]
    else:
        raise ValueError(
            f"{name}: shape {array.shape} is not a frame; give (rows, columns) grey or "
            "(rows, columns, 3 or 4) RGB(A)"
        )
    height, width = array.shape[:2]
    samples = np.ascontiguousarray(array, dtype=np.float32)
    return samples.tobytes(), width, height, channels


def _attr(value: Any) -> Any:
    if isinstance(value, tuple):
        dtype, raw = value
        data = np.frombuffer(raw, dtype=dtype).copy()
        return data[0] if data.size == 1 else data
    return value


def _dataset(cdf: Dict[str, Any]) -> xr.Dataset:
    """The NetCDF dictionary of the compiled module as an xarray Dataset, CF-decoded."""
    sizes = cdf["dims"]
    variables = {}
    for name, (dims, dtype, raw, attrs) in cdf["vars"].items():
        shape = tuple(sizes[d] for d in dims)
        data = np.frombuffer(raw, dtype=dtype).reshape(shape).copy()
        variables[name] = xr.Variable(
            tuple(dims), data, attrs={k: _attr(v) for k, v in attrs.items()}
        )
    raw_ds = xr.Dataset(variables, attrs={k: _attr(v) for k, v in cdf["attrs"].items()})
    return xr.decode_cf(raw_ds)


def piv(
    frame_a: Frame,
    frame_b: Frame,
    *,
    window: Union[int, Tuple[int, int]] = 128,
    step: Optional[Union[int, Tuple[int, int]]] = None,
    overlap: Optional[float] = None,
    passes: Optional[Union[str, Sequence[int]]] = None,
    pre: Optional[Union[str, Sequence[str]]] = None,
    validate: Optional[Union[str, Sequence[str]]] = None,
    replace: Optional[str] = None,
    subpixel: Optional[str] = None,
    backend: str = "auto",
    roi: Optional[Tuple[int, int, int, int]] = None,
    **options: Any,
) -> xr.Dataset:
    """Correlates frame A with frame B, as ``tecpiv piv A B -o field.nc`` with these flags.

    Frames are paths or arrays: 2-D grey, or 3-D (rows, columns, 3|4) colour turned grey as
    the command line turns a colour file grey (``grey_from="luma"`` by default), of uint8,
    uint16, float32 or float64 in their own scale. Any further flag of ``tecpiv piv`` is a
    keyword (``threads=2``, ``min_snr=1.3``, ``derivatives=True``, ``dt=60``, …).

    Returns the field as the Dataset that ``xarray.open_dataset`` would give for the NetCDF
    file the command writes.
    """
    flags = _flags(
        dict(
            window=window,
            step=step,
            overlap=overlap,
            passes=passes,
            pre=pre,
            validate=validate,
            replace=replace,
            subpixel=subpixel,
            backend=backend,
            roi=roi,
            **options,
        )
    )
    cdf = _tecpiv.piv(_frame(frame_a, "frame_a"), _frame(frame_b, "frame_b"), flags)
    return _dataset(cdf)


def synth(**options: Any) -> Tuple[np.ndarray, np.ndarray, xr.Dataset]:
    """Renders a synthetic pair, as ``tecpiv synth`` does, in memory.

    Keywords are the flags of ``tecpiv synth`` (``flow="uniform", u=1.3, v=-0.7``,
    ``size=(512, 256)``, ``seed=3``, ``window=32, step=16`` for the exact field's grid, …).
    Returns frames A and B (uint8, or uint16 with ``bits=16``; whole grey levels exactly as
    the written TIFF files hold them) and the exact displacement field on the grid.
    """
    a, b, width, height, bits, exact = _tecpiv.synth(_flags(options))
    dtype = np.uint16 if bits == 16 else np.uint8
    frames = [
        np.frombuffer(raw, dtype=np.float32).reshape(height, width).astype(dtype)
        for raw in (a, b)
    ]
    return frames[0], frames[1], _dataset(exact)


def open_series(path: Union[str, "os.PathLike[str]"]) -> xr.Dataset:
    """A field or series file written by tecpiv (``series.nc``: dims t, y, x), in memory.

    Needs no NetCDF library: the file is read by the compiled module.
    """
    return _dataset(_tecpiv.open(os.fspath(path)))


def run(
    project_path: Union[str, "os.PathLike[str]"],
    shard: Optional[Union[str, Tuple[int, int]]] = None,
    *,
    progress: bool = False,
    **options: Any,
) -> Optional[str]:
    """Runs the batch of a project file, as ``tecpiv run PROJECT``.

    ``shard=(k, n)`` or ``"k/n"`` runs the k-th of n blocks of pairs (the series is then made
    by ``tecpiv cumulate``); further keywords are flags of ``tecpiv run`` (``backend``,
    ``threads``, ``pairs="0:10"``, …). Returns the path of the project's series file when it
    exists after the run, else None. Raises ``RuntimeError`` when some pairs failed (their
    reasons are printed on stderr, as by the command).
    """
    if isinstance(shard, tuple):
        shard = "/".join(str(s) for s in shard)
    flags = _flags(dict(shard=shard, quiet=not progress, **options))
    complete, series = _tecpiv.run(flags + ["--", os.fspath(project_path)])
    if not complete:
        raise RuntimeError(
            f"{project_path}: some pairs failed (see the messages above); the others were "
            "written"
        )
    return os.fspath(series) if os.path.isfile(series) else None


#: Global attributes of a tecpiv field that hold its grid, in the order the compiled module
#: takes them (after nx, ny): the NetCDF writer's own list.
_GRID_ATTRS = tuple(_tecpiv.GRID_ATTRS)


def derivatives(
    ds: xr.Dataset,
    *,
    dt: Optional[float] = None,
    scale: Optional[float] = None,
    scheme: Optional[str] = None,
) -> xr.Dataset:
    """The strain and rotation fields of a pixel field, as ``tecpiv piv --derivatives``.

    ``ds`` is one field from :func:`piv` or :func:`open_series` (``series.isel(t=k)``);
    ``scale`` (px/mm) gives lengths in mm, ``dt`` (s, else the field's ``delta_t``) rates per
    second, ``scheme`` the stencils (``second_order``, ``fourth_order``). Returns ``ds`` with
    the derivative variables added (or replaced).
    """
    if set(ds["u"].dims) != {"y", "x"}:
        raise ValueError(
            f"derivatives: u has dims {ds['u'].dims}; give one field (dims y, x), e.g. "
            "series.isel(t=k)"
        )
    if ds["u"].attrs.get("units") not in ("px", "pix"):
        raise ValueError(
            "derivatives: the field is calibrated (u in "
            f"{ds['u'].attrs.get('units')}); tecpiv takes derivatives of calibrated fields "
            "in board axes when it correlates them (piv(..., calib=..., derivatives=True))"
        )
    missing = [k for k in _GRID_ATTRS if k not in ds.attrs]
    if missing:
        raise ValueError(f"derivatives: not a tecpiv field, attributes {missing} missing")
    grid = [ds.sizes["x"], ds.sizes["y"]] + [int(ds.attrs[k]) for k in _GRID_ATTRS]

    def raw(name: str, dtype) -> bytes:
        return np.ascontiguousarray(ds[name].transpose("y", "x").values, dtype=dtype).tobytes()

    delta_t = ds.attrs.get("delta_t")
    flags = _flags(
        dict(derivatives=True, dt=dt, scale=scale, derivative_scheme=scheme)
    )
    out = _dataset(
        _tecpiv.derivatives(
            grid,
            raw("u", np.float32),
            raw("v", np.float32),
            raw("status", np.int32),
            raw("interpolated", np.int32),
            None if delta_t is None else float(delta_t),
            flags,
        )
    )
    known = {"x", "y", "u", "v", "chc", "status", "interpolated", "snr", "peak_ratio"}
    added = [name for name in out.data_vars if name not in known]
    return ds.assign({name: out[name] for name in added})


def to_pivpy(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` with pivpy's dimension order (y, x, t), a one-step ``t`` added to a single field.

    pivpy's ``ds.piv.vorticity()``, ``strain()``, ``divergence()`` and ``quiver()`` work on a
    field as tecpiv returns it; its averages and filters want a ``t`` dimension last.
    """
    if "t" not in ds.dims:
        ds = ds.expand_dims(t=[0.0])
    return ds.transpose("y", "x", "t", ...)
