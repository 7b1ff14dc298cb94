#!/usr/bin/env python3
"""Opens tecpiv's output files with other tools' readers and checks their values.

Not run by CI. Needs a venv with xarray, scipy, netCDF4, pandas and, when available, pivpy,
openpiv and vtk:

    python3 -m venv /work/venv-check
    /work/venv-check/bin/pip install xarray scipy netCDF4 pivpy openpiv vtk
    cargo run --example write_sample_outputs -- /tmp/tecpiv-samples
    /work/venv-check/bin/python tools/check_outputs.py /tmp/tecpiv-samples

The sample field (examples/write_sample_outputs.rs) is a solid rotation, u = -0.01 (y - 96),
v = 0.01 (x - 128), with a known status pattern, so every value is recomputed here from the
coordinates rather than taken from another tecpiv file. Prints one line per check and exits 1
if any failed.
"""

import sys
import warnings
from pathlib import Path

import numpy as np

OMEGA = np.float32(0.01)
NX, NY = 15, 11  # 256×192 image, window 32, step 16
FAILED = []


def check(name, cond, detail=""):
    print(("ok    " if cond else "FAIL  ") + name + (f"  ({detail})" if detail else ""))
    if not cond:
        FAILED.append(name)


def truth():
    """Coordinates, u, v, status and chc of the sample field, y down, x fastest."""
    x = 0.0 + 15.5 + 16.0 * np.arange(NX)  # margin 0: 14*16+32 = 256
    y = 0.0 + 15.5 + 16.0 * np.arange(NY)  # 10*16+32 = 192
    X, Y = np.meshgrid(x, y)
    u = (-OMEGA * (Y.astype(np.float32) - np.float32(96.0))).astype(np.float32)
    v = (OMEGA * (X.astype(np.float32) - np.float32(128.0))).astype(np.float32)
    k = np.arange(NX * NY).reshape(NY, NX)
    ix = np.broadcast_to(np.arange(NX), (NY, NX))
    status = np.zeros((NY, NX), int)
    status[(k % 7 == 3) | (k % 11 == 5)] = 4
    status[k == 20] = 6
    status[ix == 0] = 1
    interp = (ix != 0) & (k != 20) & (k % 11 == 5)
    u[k == 20] = np.nan
    v[k == 20] = np.nan
    chc = ((status == 0) | interp).astype(int)
    return x, y, u, v, status, interp, chc


def close(a, b, tol=1e-6):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    return a.shape == b.shape and np.allclose(a, b, atol=tol, rtol=0, equal_nan=True)


def check_xarray(d):
    import xarray as xr

    x, y, u, v, status, interp, chc = truth()
    for engine in ("scipy", "netcdf4"):
        try:
            ds = xr.open_dataset(d / "field.nc", engine=engine)
        except Exception as e:  # noqa: BLE001
            check(f"xarray[{engine}] opens field.nc", False, repr(e))
            continue
        check(f"xarray[{engine}] dims y, x", dict(ds.sizes) == {"y": NY, "x": NX}, str(dict(ds.sizes)))
        check(f"xarray[{engine}] coords", close(ds.x, x) and close(ds.y, y))
        check(f"xarray[{engine}] u, v (NaN where no correlation)", close(ds.u, u) and close(ds.v, v))
        check(f"xarray[{engine}] u dims", ds.u.dims == ("y", "x"), str(ds.u.dims))
        check(f"xarray[{engine}] chc", close(ds.chc, chc))
        check(f"xarray[{engine}] status", close(ds.status, status))
        check(f"xarray[{engine}] interpolated", close(ds.interpolated, interp))
        check(f"xarray[{engine}] omega", close(ds.omega, np.full((NY, NX), 2 * OMEGA)))
        check(f"xarray[{engine}] units", ds.u.attrs.get("units") == "px" and ds.x.attrs.get("units") == "px"
              and ds.omega.attrs.get("units") == "1/frame")
        fill = ds.u.encoding.get("_FillValue")
        check(f"xarray[{engine}] _FillValue NaN", fill is not None and np.isnan(fill), repr(fill))
        check(f"xarray[{engine}] flag_meanings", ds.status.attrs.get("flag_meanings", "").split()[0] == "valid")
        check(f"xarray[{engine}] global attrs",
              ds.attrs.get("pivpy_schema_version") == "1" and float(ds.attrs.get("delta_t")) == 1.0
              and ds.attrs.get("engine") == "cpu" and "frame_a.tif" in ds.attrs.get("input_files", ""),
              str({k: ds.attrs[k] for k in ("pivpy_schema_version", "delta_t", "engine")}))
        ds.close()
    ds = xr.open_dataset(d / "series.nc", engine="scipy")
    check("xarray series dims t, y, x", ds.u.dims == ("t", "y", "x") and ds.sizes["t"] == 3, str(ds.u.dims))
    check("xarray series t", close(ds.t, [0, 10, 20]))
    check("xarray series u per frame", all(close(ds.u.isel(t=i), u + i) for i in range(3)))
    ds.close()


def check_pivpy(d):
    try:
        from pivpy import io as pio
        from pivpy import pivpy  # noqa: F401  registers the .piv accessor
        from pivpy.schema import validate
    except Exception as e:  # noqa: BLE001
        check("pivpy importable", False, repr(e))
        return
    x, y, u, v, status, interp, chc = truth()
    u0 = np.nan_to_num(u)
    v0 = np.nan_to_num(v)

    ds = pio.read_piv(d / "field.nc")
    try:
        validate(ds)
        check("pivpy read_piv(field.nc) passes pivpy's schema", True)
    except ValueError as e:
        check("pivpy read_piv(field.nc) passes pivpy's schema", False, str(e))
    check("pivpy nc u, v, chc", close(ds.u.isel(t=0), u) and close(ds.v.isel(t=0), v)
          and close(ds.chc.isel(t=0), chc))
    check("pivpy nc delta_t", float(ds.attrs.get("delta_t")) == 1.0)
    try:
        vort = ds.piv.vorticity()
        check("pivpy .piv.vorticity() runs on our NetCDF", "w" in vort or len(vort.data_vars) > 0)
    except Exception as e:  # noqa: BLE001
        check("pivpy .piv.vorticity() runs on our NetCDF", False, repr(e))

    ds = pio.read_piv(d / "series.nc")
    check("pivpy read_piv(series.nc) has 3 frames", ds.sizes.get("t") == 3 and ds.u.dims == ("y", "x", "t"),
          f"{dict(ds.sizes)} {ds.u.dims}")
    check("pivpy series frame 2", close(ds.u.isel(t=2), u + 2))

    ds = pio.read_piv(d / "field.csv")
    check("pivpy read_piv(field.csv) u, v, chc", close(ds.u.isel(t=0), u) and close(ds.v.isel(t=0), v)
          and close(ds.chc.isel(t=0), chc))

    ds = pio.read_piv(d / "field.pivpy.txt")
    check("pivpy read_piv(field.pivpy.txt) coords", close(ds.x, x) and close(ds.y, y))
    check("pivpy read_piv(field.pivpy.txt) u, v, chc", close(ds.u.isel(t=0), u0) and close(ds.v.isel(t=0), v0)
          and close(ds.chc.isel(t=0), chc))

    ds = pio.read_piv(d / "field.vec")
    check("pivpy read_piv(field.vec) (Tecplot) coords", close(ds.x, x) and close(ds.y, y))
    check("pivpy read_piv(field.vec) u, v, chc", close(ds.u.isel(t=0), u0) and close(ds.v.isel(t=0), v0)
          and close(ds.chc.isel(t=0), chc))
    check("pivpy .vec units", ds.x.attrs.get("units") == "px" and ds.u.attrs.get("units") == "px",
          f"{ds.x.attrs.get('units')} {ds.u.attrs.get('units')}")

    # pivpy 0.4 reads column 5 of OpenPIV's 6-column files as chc (1 = valid) and folds the
    # mask column in with 0 = invalid, so an OpenPIV file reads back as all invalid.
    ds = pio.read_piv(d / "field.txt")
    check("pivpy misreads OpenPIV's 6-column text (known, hence the pivpy format)",
          float(ds.chc.sum()) != chc.sum(), f"chc sum {float(ds.chc.sum())} vs {chc.sum()}")


def check_openpiv(d):
    x, y, u, v, status, interp, chc = truth()
    a = np.loadtxt(d / "field.txt")
    check("OpenPIV text: 6 columns, one row per vector", a.shape == (NX * NY, 6), str(a.shape))
    with open(d / "field.txt") as f:
        check("OpenPIV header", f.readline().rstrip("\n") == "# x\ty\tu\tv\tflags\tmask")
    # y reversed within the grid, v negated; x fastest, rows of the image from the top.
    yup = y[::-1]
    check("OpenPIV x, y up", close(a[:, 0], np.tile(x, NY)) and close(a[:, 1], np.repeat(yup, NX)))
    check("OpenPIV u, -v (%.4e)", close(a[:, 2], u.ravel(), 1e-4) and close(a[:, 3], -v.ravel(), 1e-4))
    flags = np.where(interp, 2, np.where(status == 0, 0, 1)).ravel()
    check("OpenPIV flags, mask", close(a[:, 4], flags) and close(a[:, 5], (status == 1).ravel()))
    try:
        import matplotlib

        matplotlib.use("Agg")
        from openpiv import tools

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tools.display_vector_field(str(d / "field.txt"), scale=10)
        check("openpiv.tools.display_vector_field reads field.txt", True)
    except ImportError as e:
        check("openpiv importable", False, repr(e))
    except Exception as e:  # noqa: BLE001
        check("openpiv.tools.display_vector_field reads field.txt", False, repr(e))


def check_pivlab(d):
    x, y, u, v, status, interp, chc = truth()
    raw = (d / "field.pivlab.txt").read_bytes()
    check("PIVlab text: CRLF line ends only", raw.count(b"\r\n") == raw.count(b"\n") == 3 + NX * NY)
    a = np.genfromtxt(d / "field.pivlab.txt", delimiter=",", skip_header=3)
    check("PIVlab: 6 columns", a.shape == (NX * NY, 6), str(a.shape))
    # MATLAB column order: y fastest.
    check("PIVlab: y fastest", close(a[:, 0], np.repeat(x, NY)) and close(a[:, 1], np.tile(y, NX)))
    uu = np.where(chc == 1, u, np.nan).T.ravel()
    vv = np.where(chc == 1, v, np.nan).T.ravel()
    check("PIVlab: u, v with NaN for unusable", close(a[:, 2], uu, 1e-9) and close(a[:, 3], vv, 1e-9))
    kind = np.where(interp, 2, np.where(status == 0, 1, np.where(status == 1, 0, 2))).T.ravel()
    check("PIVlab: vector type", close(a[:, 4], kind))


def check_vtk(d):
    x, y, u, v, status, interp, chc = truth()
    try:
        import vtk
        from vtk.util.numpy_support import vtk_to_numpy
    except Exception as e:  # noqa: BLE001
        check("vtk importable (skipped VTK check)", True, repr(e))
        return
    r = vtk.vtkStructuredPointsReader()
    r.SetFileName(str(d / "field.vtk"))
    r.ReadAllScalarsOn()
    r.ReadAllVectorsOn()
    r.Update()
    img = r.GetOutput()
    check("VTK dimensions", img.GetDimensions() == (NX, NY, 1), str(img.GetDimensions()))
    check("VTK origin, spacing", close(img.GetOrigin(), (x[0], y[0], 0)) and close(img.GetSpacing(), (16, 16, 1)))
    pd = img.GetPointData()
    disp = vtk_to_numpy(pd.GetArray("displacement"))
    check("VTK displacement (nan read as NaN)", close(disp[:, 0], u.ravel()) and close(disp[:, 1], v.ravel()))
    check("VTK chc, status", close(vtk_to_numpy(pd.GetArray("chc")), chc.ravel())
          and close(vtk_to_numpy(pd.GetArray("status")), status.ravel()))
    check("VTK omega", close(vtk_to_numpy(pd.GetArray("omega")), np.full(NX * NY, 2 * OMEGA)))


def main():
    d = Path(sys.argv[1] if len(sys.argv) > 1 else "sample-outputs")
    check_xarray(d)
    check_pivpy(d)
    check_openpiv(d)
    check_pivlab(d)
    check_vtk(d)
    print(f"\n{len(FAILED)} failed" if FAILED else "\nall checks passed")
    sys.exit(1 if FAILED else 0)


if __name__ == "__main__":
    main()
