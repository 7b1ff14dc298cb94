"""The Python package against the command line and against exact synthetic fields.

The command line binary is `target/release/tecpiv` of this clone (built by `cargo test
--release`) or `$TECPIV_BIN`. Reading its NetCDF files with xarray needs scipy; one test
uses pivpy's accessor on a Dataset.
"""

import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import tecpiv

ROOT = Path(__file__).resolve().parents[2]

#: A uniform flow with non-integer shifts, different in u and v.
U, V = 2.3, -1.4
SIZE = (256, 192)
SEED = 5


def binary() -> Path:
    path = Path(os.environ.get("TECPIV_BIN", ROOT / "target" / "release" / "tecpiv"))
    assert path.is_file(), f"{path}: build it first (cargo build --release) or set TECPIV_BIN"
    return path


def cli(*args) -> None:
    subprocess.run([str(binary()), *map(str, args)], check=True, capture_output=True)


@pytest.fixture(scope="module")
def pair_files(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth")
    cli("synth", "--flow", "uniform", f"--u={U}", f"--v={V}", "--size", "256x192",
        "--seed", SEED, "-o", out)
    return out / "frame_0000.tif", out / "frame_0001.tif"


@pytest.fixture(scope="module")
def pair_arrays():
    return tecpiv.synth(flow="uniform", u=U, v=V, size=SIZE, seed=SEED)


def cli_field(tmp_path, a, b, flags):
    out = tmp_path / "cli.nc"
    cli("piv", a, b, "-o", out, *flags)
    with xr.open_dataset(out, engine="scipy") as ds:
        return ds.load()


CLI_FLAGS = ["--window", "32", "--overlap", "50", "--validate", "median", "--replace",
             "laplacian", "--backend", "cpu", "--threads", "2"]
KEYWORDS = dict(window=32, overlap=50, validate="median", replace="laplacian",
                backend="cpu", threads=2)


def test_version_is_the_crate_version():
    text = (ROOT / "Cargo.toml").read_text()
    assert f'version = "{tecpiv.__version__}"' in text


def test_dataset_equals_the_command_lines_netcdf(pair_files, tmp_path):
    a, b = pair_files
    expected = cli_field(tmp_path, a, b, CLI_FLAGS)
    got = tecpiv.piv(a, b, **KEYWORDS)
    xr.testing.assert_identical(got, expected)
    assert got.u.dims == ("y", "x") and got.u.attrs["units"] == "px"
    assert got.attrs["engine"] == "cpu" and "window_x = 32" in got.attrs["settings"]
    assert {"u", "v", "chc", "status", "snr"} <= set(got.data_vars)


def test_arrays_give_the_fields_of_the_files(pair_files, pair_arrays, tmp_path):
    a, b, _ = pair_arrays
    assert a.dtype == np.uint8 and a.shape == (SIZE[1], SIZE[0])
    expected = cli_field(tmp_path, *pair_files, CLI_FLAGS)
    got = tecpiv.piv(a, b, **KEYWORDS)
    for name in ["u", "v", "status", "snr", "peak_ratio", "x", "y"]:
        np.testing.assert_array_equal(got[name].values, expected[name].values, err_msg=name)
    assert got.attrs["input_files"] == '["frame_a","frame_b"]'


def test_accuracy_on_a_uniform_pair_against_the_exact_field(pair_arrays):
    a, b, exact = pair_arrays
    ds = tecpiv.piv(a, b, window=32, step=16, backend="cpu")
    assert ds.sizes == exact.sizes
    np.testing.assert_array_equal(ds.x.values, exact.x.values)
    ok = ds.chc.values == 1
    assert ok.mean() > 0.95
    err = np.hypot(ds.u.values - exact.u.values, ds.v.values - exact.v.values)[ok]
    assert np.sqrt(np.mean(err**2)) < 0.1, np.sqrt(np.mean(err**2))


def test_accuracy_on_a_rankine_vortex_with_passes():
    a, b, exact = tecpiv.synth(flow="rankine", size=(384, 384), seed=2, window=32, step=16,
                               max_displacement=3.3)
    ds = tecpiv.piv(a, b, passes="64,32", overlap=50, backend="cpu")
    # The exact field lives on its own grid: compare at the positions the field has.
    truth = exact.interp(x=ds.x, y=ds.y)
    ok = (ds.chc.values == 1) & np.isfinite(truth.u.values)
    assert ok.sum() > 100
    err = np.hypot(ds.u.values - truth.u.values, ds.v.values - truth.v.values)[ok]
    assert np.sqrt(np.mean(err**2)) < 0.25, np.sqrt(np.mean(err**2))


def test_dtypes_and_rgb_give_the_same_field(pair_arrays):
    a, b, _ = pair_arrays
    base = tecpiv.piv(a, b, window=32, step=16, backend="cpu")
    for dtype in [np.float32, np.float64]:
        ds = tecpiv.piv(a.astype(dtype), b.astype(dtype), window=32, step=16, backend="cpu")
        np.testing.assert_array_equal(ds.u.values, base.u.values, err_msg=str(dtype))
    wide = tecpiv.piv(a.astype(np.uint16) * 257, b.astype(np.uint16) * 257, window=32,
                      step=16, backend="cpu")
    np.testing.assert_allclose(wide.u.values, base.u.values, atol=1e-3)
    # A grey triple is its grey value under the luma weights; one channel picked by grey_from.
    rgb = [np.stack([f, f, f], axis=2) for f in (a, b)]
    ds = tecpiv.piv(*rgb, window=32, step=16, backend="cpu")
    np.testing.assert_allclose(ds.u.values, base.u.values, atol=1e-4)
    green = [np.stack([np.zeros_like(f), f, 255 - f, np.full_like(f, 7)], axis=2)
             for f in (a, b)]
    ds = tecpiv.piv(*green, window=32, step=16, backend="cpu", grey_from="g")
    np.testing.assert_array_equal(ds.u.values, base.u.values)


def test_bad_arguments_raise_with_tecpivs_message(pair_arrays, tmp_path):
    a, b, _ = pair_arrays
    with pytest.raises(ValueError, match="window"):
        tecpiv.piv(a, b, window=0)
    with pytest.raises(ValueError, match="larger than the 256×192 image frame_a"):
        tecpiv.piv(a, b, window=512)
    with pytest.raises(ValueError, match="bogus"):
        tecpiv.piv(a, b, validate="bogus")
    with pytest.raises(ValueError, match="--no-such-flag"):
        tecpiv.piv(a, b, no_such_flag=3)
    with pytest.raises(ValueError, match="overlap"):
        tecpiv.piv(a, b, window=32, overlap=100)
    with pytest.raises(ValueError, match="frame A is 256×192 but frame B is 256×184"):
        tecpiv.piv(a, b[:-8], window=32)
    missing = tmp_path / "missing.tif"
    with pytest.raises(OSError, match="missing.tif"):
        tecpiv.piv(missing, missing, window=32)
    with pytest.raises(TypeError, match="int64"):
        tecpiv.piv(a.astype(np.int64), b, window=32)
    with pytest.raises(ValueError, match="shape"):
        tecpiv.piv(a.ravel(), b, window=32)


def timed(f):
    start = time.perf_counter()
    f()
    return time.perf_counter() - start


@pytest.fixture(scope="module")
def large_pair():
    a, b, _ = tecpiv.synth(flow="uniform", u=U, v=V, size=(1024, 1024), seed=3)
    return a, b


def test_python_runs_while_tecpiv_correlates(large_pair):
    a, b = large_pair
    call = threading.Thread(
        target=lambda: tecpiv.piv(a, b, window=32, step=8, backend="cpu", threads=1)
    )
    start = time.perf_counter()
    last, longest = start, 0.0
    call.start()
    while call.is_alive():
        now = time.perf_counter()
        longest, last = max(longest, now - last), now
    duration = time.perf_counter() - start
    # Holding the GIL, the call would stop this loop for the whole correlation.
    assert duration > 0.1 and longest < 0.25 * duration, (longest, duration)


def test_two_threads_correlate_at_once(large_pair):
    a, b = large_pair

    def one(threads=1):
        tecpiv.piv(a, b, window=32, step=8, backend="cpu", threads=threads)

    def two():
        threads = [threading.Thread(target=one) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()

    one()
    single = min(timed(one) for _ in range(2))
    # The parallelism this machine gives right now, measured by one pair on two threads of
    # tecpiv's own pool (no Python threads involved); on an idle two-core machine about 2.
    pooled = min(timed(lambda: one(2)) for _ in range(2))
    double = min(timed(two) for _ in range(2))
    # Two pairs from two Python threads take about what two pairs on the pool take
    # (2 × pooled); serialised by the GIL they would take 2 × single.
    assert double < 1.5 * 2 * pooled, (single, pooled, double)
    assert double < 1.6 * single or pooled > 0.8 * single, (single, pooled, double)


def test_open_series_reads_the_command_lines_file(pair_files, tmp_path):
    expected = cli_field(tmp_path, *pair_files, CLI_FLAGS)
    xr.testing.assert_identical(tecpiv.open_series(tmp_path / "cli.nc"), expected)
    with pytest.raises(OSError, match="nothing.nc"):
        tecpiv.open_series(tmp_path / "nothing.nc")


def test_derivatives_of_a_solid_rotation():
    degrees = 1.3
    angle = np.deg2rad(degrees)
    a, b, _ = tecpiv.synth(flow="rotation", angle=degrees, size=(384, 384), seed=4)
    ds = tecpiv.piv(a, b, window=32, step=16, backend="cpu")
    d = tecpiv.derivatives(ds)
    # Rotating by `angle` counter-clockwise on screen (y down): du/dy = sin, dv/dx = -sin.
    inner = d.isel(x=slice(2, -2), y=slice(2, -2))
    np.testing.assert_allclose(float(inner.du_dy.median()), np.sin(angle), rtol=0.1)
    np.testing.assert_allclose(float(inner.dv_dx.median()), -np.sin(angle), rtol=0.1)
    assert abs(float(inner.div.median())) < 0.1 * angle
    # The same code as the command line's --derivatives.
    direct = tecpiv.piv(a, b, window=32, step=16, backend="cpu", derivatives=True)
    np.testing.assert_array_equal(direct.omega.values, d.omega.values)
    with pytest.raises(ValueError, match="scale"):
        tecpiv.derivatives(ds, scale=-1)


def test_openpiv_shim_keeps_openpivs_shape_and_signs():
    # 250×190 px: OpenPIV's get_field_shape gives (190 - 32) // 20 + 1 rows and
    # (250 - 32) // 20 + 1 columns for 32-px windows overlapping by 12.
    a, b, _ = tecpiv.synth(flow="uniform", u=U, v=V, size=(250, 190), seed=8)
    u, v, s2n = tecpiv.extended_search_area_piv(a, b, window_size=32, overlap=12, dt=2.0,
                                                sig2noise_method="peak2peak")
    assert u.shape == v.shape == s2n.shape == (8, 11)
    # Pixels per dt, v positive downwards as OpenPIV returns it.
    np.testing.assert_allclose(np.median(u), U / 2, atol=0.05)
    np.testing.assert_allclose(np.median(v), V / 2, atol=0.05)
    assert np.median(s2n) > 1.5
    # A larger search area: windows centred in 48-px areas, 48 - 16 px apart.
    big_u, big_v = 7.6, -5.3
    a, b, _ = tecpiv.synth(flow="uniform", u=big_u, v=big_v, size=(256, 256), seed=9)
    u, v, _ = tecpiv.extended_search_area_piv(a, b, window_size=32, overlap=16,
                                              search_area_size=48)
    assert u.shape == ((256 - 48) // 32 + 1,) * 2
    np.testing.assert_allclose(np.median(u), big_u, atol=0.1)
    np.testing.assert_allclose(np.median(v), big_v, atol=0.1)
    with pytest.raises(ValueError, match="subpixel_method 'centroid'"):
        tecpiv.extended_search_area_piv(a, b, 32, 16, subpixel_method="centroid")
    with pytest.raises(ValueError, match="Overlap has to be smaller"):
        tecpiv.extended_search_area_piv(a, b, 32, 32)


def test_run_a_project_and_open_its_series(tmp_path):
    cli("synth", "--flow", "uniform", f"--u={U}", f"--v={V}", "--size", "192x160",
        "--frames", 3, "--seed", 6, "-o", tmp_path / "frames")
    project = tmp_path / "tecpiv.toml"
    cli("init", project)
    series = tecpiv.run(project, backend="cpu", threads=2)
    assert series == str(tmp_path / "results" / "series.nc")
    ds = tecpiv.open_series(series)
    with xr.open_dataset(series, engine="scipy") as expected:
        xr.testing.assert_identical(ds, expected.load())
    assert ds.u.dims == ("t", "y", "x") and ds.sizes["t"] == 2
    ok = ds.chc.values == 1
    np.testing.assert_allclose(np.median(ds.u.values[ok]), U, atol=0.05)
    np.testing.assert_allclose(np.median(ds.v.values[ok]), V, atol=0.05)
    with pytest.raises(ValueError, match="3/2"):
        tecpiv.run(project, shard=(3, 2))
    with pytest.raises(OSError, match="nothing.toml"):
        tecpiv.run(tmp_path / "nothing.toml")


def test_to_pivpy_orders_the_dimensions_as_pivpy(pair_arrays):
    a, b, _ = pair_arrays
    ds = tecpiv.piv(a, b, window=32, step=16, backend="cpu")
    p = tecpiv.to_pivpy(ds)
    assert p.u.dims == ("y", "x", "t") and p.sizes["t"] == 1
    np.testing.assert_array_equal(p.u.values[:, :, 0], ds.u.values)
    assert tecpiv.to_pivpy(p).u.dims == ("y", "x", "t")


def test_pivpy_reads_the_dataset():
    # pivpy's accessor registers on import; its vorticity dv/dx − du/dy of a solid rotation by
    # `angle` (y down on screen) is −2 sin(angle) everywhere.
    from pivpy import pivpy  # noqa: F401

    degrees = 1.3
    a, b, _ = tecpiv.synth(flow="rotation", angle=degrees, size=(384, 384), seed=4)
    ds = tecpiv.piv(a, b, window=32, step=16, backend="cpu")
    w = ds.piv.vorticity().w.isel(x=slice(2, -2), y=slice(2, -2))
    np.testing.assert_allclose(float(w.median()), -2 * np.sin(np.deg2rad(degrees)), rtol=0.02)
    # Its averages want (y, x, t): to_pivpy gives that order.
    mean = tecpiv.to_pivpy(ds).piv.average
    np.testing.assert_allclose(mean.u.values, ds.u.values)
