#!/usr/bin/env python3
"""Opens calibrated tecpiv NetCDF files (mm, board axes, y up) with xarray and checks the units
and axes that docs/formats.md promises. Not run by CI; needs xarray and netCDF4 (or scipy):

    B=target/release/tecpiv; D=/tmp/tecpiv-calibrated; mkdir -p $D
    $B calibrate tests/data/calibration/bouguet_left01.jpg --board 9x6 --square 30 \\
        --method homography -o $D/cal.toml
    $B piv tests/data/calibration/bouguet_left01.jpg tests/data/calibration/bouguet_left02.jpg \\
        -o $D/rect.nc --window 64 --step 32 --calib $D/cal.toml --rectify
    $B piv tests/data/calibration/bouguet_left01.jpg tests/data/calibration/bouguet_left02.jpg \\
        -o $D/source.nc --window 64 --step 32 --calib $D/cal.toml --dt 2 --derivatives
    printf '[images]\\nlist = ["%s", "%s", "%s"]\\n[calibration]\\nfile = "cal.toml"\\n[piv]\\nwindow = 64\\nstep = 32\\n[output]\\ncumulative = true\\n' \\
        $PWD/tests/data/calibration/bouguet_left0{1,2,1}.jpg > $D/series.toml
    $B run $D/series.toml        # the series of frames as taken: $D/results/series.nc
    /work/venv-check/bin/python tools/check_calibrated.py $D

The board photographs are not a particle pair: the displacements mean nothing, only units,
axes and coordinates are checked. Prints one line per check and exits 1 if any failed.
"""

import sys
from pathlib import Path

import numpy as np
import xarray as xr

FAILED = []


def check(name, cond, detail=""):
    print(("ok    " if cond else "FAIL  ") + name + (f"  ({detail})" if detail else ""))
    if not cond:
        FAILED.append(name)


def rectified(path):
    ds = xr.open_dataset(path)
    for name in ["x", "y", "u", "v"]:
        check(f"rect: {name} units mm", ds[name].attrs.get("units") == "mm", ds[name].attrs)
    check("rect: 1-D coordinates x, y", ds.x.dims == ("x",) and ds.y.dims == ("y",))
    check("rect: x grows right", bool(np.all(np.diff(ds.x.values) > 0)))
    # Row 0 is the top of the image: y up means y falls along the row index.
    check("rect: y grows up (falls with the row)", bool(np.all(np.diff(ds.y.values) < 0)))
    dx = np.diff(ds.x.values)
    dy = np.diff(ds.y.values)
    check("rect: regular mm spacing", np.allclose(dx, dx[0]) and np.allclose(-dy, dx[0]))
    check("rect: v long_name says up", "up" in ds.v.attrs.get("long_name", ""))
    check("rect: no 2-D positions", "x_world" not in ds.variables)
    # Selecting by board position works as for any xarray grid.
    x0, y0 = float(ds.x[3]), float(ds.y[2])
    check("rect: sel by mm", float(ds.u.sel(x=x0, y=y0)) == float(ds.u[2, 3])
          or np.isnan(float(ds.u[2, 3])))


def source(path):
    ds = xr.open_dataset(path)
    check("source: x, y stay camera pixels", ds.x.attrs.get("units") == "px")
    check("source: x_world, y_world are coordinates",
          "x_world" in ds.coords and "y_world" in ds.coords, list(ds.coords))
    for name in ["x_world", "y_world", "u", "v"]:
        check(f"source: {name} units mm", ds[name].attrs.get("units") == "mm")
    check("source: x_world (y, x)", ds.x_world.dims == ("y", "x"))
    check("source: u carries its board positions",
          "x_world" in ds.u.coords and "y_world" in ds.u.coords)
    yw = ds.y_world.values
    xw = ds.x_world.values
    check("source: board y falls down the image", bool(np.all(np.diff(yw, axis=0) < 0)))
    check("source: board x grows right", bool(np.all(np.diff(xw, axis=1) > 0)))
    check("source: mm/s rates with dt", ds.vx.attrs.get("units") == "mm/s"
          and ds.exx.attrs.get("units") == "1/s", (ds.vx.attrs, ds.exx.attrs))
    check("source: delta_t", ds.attrs.get("delta_t") == 2.0)


def series(path):
    """A cumulative series of frames correlated as taken: totals in mm, board axes."""
    ds = xr.open_dataset(path)
    check("series: time dimension", ds.u_eul.dims == ("t", "y", "x"), ds.u_eul.dims)
    check("series: x_world, y_world are coordinates",
          "x_world" in ds.coords and "y_world" in ds.coords, list(ds.coords))
    for name in ["u", "v", "u_eul", "v_eul", "u_lag", "v_lag", "path_length"]:
        check(f"series: {name} units mm", ds[name].attrs.get("units") == "mm", ds[name].attrs)
    check("series: v_eul along board y (up)", "board y (up)" in ds.v_eul.attrs["long_name"])
    check("series: omega counterclockwise",
          "counterclockwise" in ds.eul_omega.attrs["long_name"], ds.eul_omega.attrs)
    check("series: rotation counterclockwise",
          "counterclockwise" in ds.rotation.attrs["long_name"], ds.rotation.attrs)
    # The Eulerian total is the sum of the mm increments where none was missing.
    ok = ds.eul_missing[-1] == 0
    total = ds.u.sum("t").where(ok)
    err = float(np.nanmax(np.abs(total - ds.u_eul[-1].where(ok))))
    check("series: u_eul is the sum of the mm increments", err < 1e-3, f"{err:.2e} mm")
    # A point followed to the end has a path at least as long as its displacement.
    d = np.hypot(ds.u_lag[-1], ds.v_lag[-1])
    short = int(((ds.path_length[-1] + 1e-4) < d).sum())
    check("series: path_length ≥ |displacement|", short == 0, f"{short} shorter")


def main():
    d = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/tecpiv-calibrated")
    rectified(d / "rect.nc")
    source(d / "source.nc")
    if (d / "results" / "series.nc").exists():
        series(d / "results" / "series.nc")
    print(f"{len(FAILED)} failed" if FAILED else "all checks passed")
    sys.exit(1 if FAILED else 0)


if __name__ == "__main__":
    main()
