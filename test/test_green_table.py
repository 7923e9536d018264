"""The speed-independent Green-function table (model/green_table.py).

A CHEAP table (dt 0.1 ms, memory 20 ms, band limit 1000 Hz, df 4 Hz, 10 nodes,
bay pairs 0..2) against the directly computed real Green functions of
:mod:`wheelrail_ros.model.impulse`, and its cache.
"""

from __future__ import annotations

import numpy as np
import pytest

from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import green_table as gt
from wheelrail_ros.model import impulse, parameters
from wheelrail_ros.model.bay_pair import bay_pair_response
from wheelrail_ros.model.track import PeriodicTrack

D = 0.6
BAND = {"fmax_hz": 1000.0, "df_hz": 4.0}
CHEAP = {"dt": 1e-4, "memory": 0.02, **BAND, "nodes": 10}


@pytest.fixture(scope="module")
def track():
    return parameters.load("uic60").track


@pytest.fixture(scope="module")
def table(track):
    return gt.compute_green_table(track, reach=1.2, **CHEAP)


def _direct(track, x, xi, lag, sleeper=False):
    g = impulse.real_green_function(track, x, xi, lag * 1e-4, sleeper=sleeper, **BAND)
    return np.diagonal(g)


def test_shapes(table):
    assert table.rail_nodes.shape == (3, 201, 10, 10)  # bay pairs 0..2
    assert table.sleeper_nodes.shape == (3, 201, 10)  # sleeper bays 1..3
    assert table.reach == pytest.approx(2 * D)
    assert table.memory == pytest.approx(0.02)


def test_bay_pair_response_equals_rail_response(track):
    # The separable form against the general solver: measured 2e-13 relative.
    solver = PeriodicTrack(track, np.arange(0.0, 1001.0, 50.0))
    x = gt.lobatto(7, D)
    for pair in (1, 3):
        got = bay_pair_response(solver, x, x, pair)
        ref = solver.rail_response(x[:, None], x[None, :] - pair * D)[..., 1]
        assert np.abs(got - ref).max() < 1e-11 * np.abs(ref).max()
    tri = x[:, None] * (x[None, :] / D)
    got = bay_pair_response(solver, x, tri, 0)
    ref = solver.rail_response(x[:, None], tri)[..., 1]
    assert np.abs(got - ref).max() < 1e-11 * np.abs(ref).max()
    got = bay_pair_response(solver, [0.0], x, 2, sleeper=True)[:, 0]
    ref = solver.sleeper_response(0, x - 2 * D)[..., 1]
    assert np.abs(got - ref).max() < 1e-11 * np.abs(ref).max()


def test_rail_pointwise_equals_direct(track, table):
    # Anywhere on the track: other bays (periodicity), loads ahead (reciprocity),
    # the same bay both sides of the drive point. Measured 2e-6 of the peak.
    rng = np.random.default_rng(3)
    x = rng.uniform(-3.0, 3.0, 30)
    xi = x + rng.uniform(-1.1, 1.1, 30)
    lag = rng.integers(0, 201, 30)
    x[:3], xi[:3], lag[:3] = [1.3, 1.3, 0.0], [1.25, 1.35, -1.2], [0, 5, 200]
    got = table.rail(x, xi, lag)
    ref = _direct(track, x, xi, lag)
    peak = np.abs(table.rail_nodes).max()
    assert np.abs(got - ref).max() < 2e-5 * peak


def test_sleeper_pointwise_equals_direct(track, table):
    # Loads behind and ahead of the sleeper (the mirror symmetry): measured 1e-10.
    k = np.array([0, 0, 2, -1, 1])
    xi = np.array([0.1, -0.7, 1.0, -0.2, 1.9])
    lag = np.array([0, 10, 50, 100, 200])
    got = table.sleeper(k, xi, lag)
    ref = [
        impulse.real_green_function(track, k[i] * D, xi[i], [lag[i] * 1e-4], sleeper=True, **BAND)[
            0
        ]
        for i in range(5)
    ]
    assert np.abs(got - np.array(ref)).max() < 1e-6 * np.abs(table.sleeper_nodes).max()


def test_rail_matrix_is_structured_rail(track, table):
    # A cross matrix: source 0.25 m behind (not a multiple of V dt), moving at 17 m/s.
    pos = np.linspace(0.0, D, 7, endpoint=False) + 2 * D
    m = table.rail_matrix(pos, 0.25, 17.0, n_lags=41)
    lag = np.arange(41)
    ref = table.rail(pos[:, None], pos[:, None] - 0.25 - 17.0 * lag * 1e-4, lag[None, :])
    np.testing.assert_allclose(m, ref, rtol=0, atol=1e-14 * np.abs(ref).max())
    direct = _direct(track, pos[3], pos[3] - 0.25 - 17.0 * lag * 1e-4, lag)
    assert np.abs(m[3] - direct).max() < 2e-5 * np.abs(table.rail_nodes).max()
    # The source ahead of the response point: reciprocity gives the same as swapping.
    ahead = table.rail_matrix(pos, -0.4, 0.0, n_lags=5)
    swapped = table.rail(pos[:, None] + 0.4, pos[:, None], np.arange(5)[None, :])
    np.testing.assert_allclose(ahead, swapped, rtol=0, atol=1e-15)


def test_green_matrix_rows_from_table(track, table):
    # compute_green_matrix assembles from the table; any table of the same dt and band
    # with enough memory and reach gives the same rows.
    settings = gm.GreenMatrixSettings(speed=24, **{**CHEAP, "memory": 0.01})
    from_table = gm.compute_green_matrix(track, settings, table=table)
    alone = gm.compute_green_matrix(track, settings)
    np.testing.assert_allclose(from_table.rail, alone.rail, rtol=0, atol=1e-15)
    np.testing.assert_allclose(from_table.sleeper, alone.sleeper, rtol=0, atol=1e-15)
    ref = _direct(track, 0.3, 0.3 - 24 * np.arange(101) * 1e-4, np.arange(101))
    assert np.abs(from_table.rail[125] - ref).max() < 2e-5 * ref.max()  # x = 0.3 m, mid span


def test_beyond_reach_and_bad_lags(table):
    with pytest.raises(ValueError, match="beyond the Green table's reach"):
        table.rail(0.0, -1.9, 0)
    with pytest.raises(ValueError, match="beyond the Green table's reach"):
        table.rail_matrix([0.0, 0.3], 0.0, 100.0)
    with pytest.raises(ValueError, match="lag must be in 0 .. 200"):
        table.rail(0.0, 0.0, 201)
    with pytest.raises(ValueError, match="whole lag indices"):
        table.rail(0.0, 0.0, 1.5)
    with pytest.raises(ValueError, match="finite"):
        table.rail(np.nan, 0.0, 0)


def test_fft_transform_equals_filon_products():
    # The Filon rule as one matrix (1/(df dt) = 2500 here: phases reduced exactly).
    f = impulse.frequency_grid(1000.0, 4.0)
    rng = np.random.default_rng(0)
    values = rng.standard_normal((3, f.size)) / (1.0 + f / 100.0)
    t = np.arange(300) * 1e-4
    got = gt.filon_transform(f, values, 1e-4, 300)
    ref = impulse.inverse_fourier_cosine(f, values.T, t).T
    assert np.abs(got - ref).max() < 1e-12 * np.abs(ref).max()
    # 1 / (df dt) not whole: phases computed.
    got = gt.filon_transform(f, values, 0.7e-4, 300)
    ref = impulse.inverse_fourier_cosine(f, values.T, np.arange(300) * 0.7e-4).T
    assert np.abs(got - ref).max() < 1e-12 * np.abs(ref).max()


def test_cache_reuses_and_extends(track, tmp_path, monkeypatch):
    calls = []
    real = gt.node_receptance

    def spy(*args, **kwargs):
        calls.append(list(args[4]))
        return real(*args, **kwargs)

    monkeypatch.setattr(gt, "node_receptance", spy)
    small = {**CHEAP, "memory": 0.005}
    a = gt.green_table(track, reach=0.6, cache_dir=tmp_path, **small)
    assert calls == [[0, 1, 2]]  # bay pairs 0..1 for the reach, and one spare
    b = gt.green_table(track, reach=1.2, cache_dir=tmp_path, **small)
    assert calls == [[0, 1, 2]]  # the time table came from the file (the spare covers 1.2 m)
    np.testing.assert_array_equal(a.rail_nodes, b.rail_nodes)
    c = gt.green_table(track, reach=1.5, cache_dir=tmp_path, **small)
    assert calls == [[0, 1, 2], [3, 4]]  # only the missing bay pairs (and a spare)
    np.testing.assert_array_equal(c.rail_nodes[:3], a.rail_nodes)
    d = gt.green_table(track, reach=1.5, cache_dir=tmp_path, **{**small, "dt": 2e-4})
    assert calls == [[0, 1, 2], [3, 4]]  # a new dt: the receptances came from the file
    assert d.n_lags == 26
    peak = np.abs(c.rail_nodes).max()
    np.testing.assert_allclose(d.rail_nodes[:, 1], c.rail_nodes[:, 2], rtol=0, atol=1e-12 * peak)
    # A damaged table file is recomputed, not trusted.
    for path in tmp_path.glob("table-*.wrgm"):
        path.write_bytes(b"garbage")
    e = gt.green_table(track, reach=1.5, cache_dir=tmp_path, **small)
    np.testing.assert_array_equal(e.rail_nodes, c.rail_nodes)
    assert not list(tmp_path.glob("*.tmp"))  # written through cache.atomic_write


def test_cached_rail_matrices_equal_the_table_and_are_reused(track, table, tmp_path, monkeypatch):
    pos = np.arange(10) * D / 10
    first = gt.cached_rail_matrices(table, pos, [0.0, 0.5], [10.0, 12.0], tmp_path)
    assert first.shape == (2, 2, 10, table.n_lags)
    np.testing.assert_array_equal(first[1, 0], table.rail_matrix(pos, 0.5, 10.0))
    monkeypatch.setattr(gt.GreenTable, "rail_matrix", lambda *a, **k: pytest.fail("recomputed"))
    again = gt.cached_rail_matrices(table, pos, [0.0, 0.5], [10.0, 12.0], tmp_path)
    np.testing.assert_array_equal(again, first)
    assert not again.flags.writeable  # mapped from the cache


def test_time_table_is_the_transform_of_every_node_pair(track, table):
    # Square bay pairs transform half their node pairs and copy the mirror images
    # (persymmetry): the table equals the transform of every node pair's own receptance.
    f = impulse.frequency_grid(**BAND)
    rail_f, sleeper_f = gt.node_receptance(track, nodes=10, pairs=range(3), **BAND)
    ref = np.moveaxis(gt.filon_transform(f, rail_f, 1e-4, 201), -1, 1)
    peak = np.abs(ref).max()
    assert np.abs(table.rail_nodes - ref).max() < 1e-12 * peak
    ref = np.moveaxis(gt.filon_transform(f, sleeper_f, 1e-4, 201), -1, 1)
    assert np.abs(table.sleeper_nodes - ref).max() < 1e-12 * np.abs(ref).max()
    # Extending a table by bay pairs 3..4 (no triangle among them) is the same transform.
    more = gt._to_table(track, 1e-4, 201, BAND["fmax_hz"], BAND["df_hz"], 10,
                        *gt.node_receptance(track, nodes=10, pairs=range(3, 5), **BAND),
                        None, first_pair=3)  # fmt: skip
    far = gt.compute_green_table(track, reach=2.4, **CHEAP)
    assert np.abs(more.rail_nodes - far.rail_nodes[3:]).max() < 1e-12 * peak


def test_matrix_from_mapped_table_equals_computed_bit_for_bit(track, table, tmp_path):
    # The cached table is a read-only map of its file, the computed one read-only too:
    # the kernels see one array type (one compiled signature) and give the same bits.
    cached = gt.green_table(track, reach=1.2, cache_dir=tmp_path, **CHEAP)
    mapped = gt.green_table(track, reach=1.2, cache_dir=tmp_path, **CHEAP)
    for t in (table, cached, mapped):
        assert not t.rail_nodes.flags.writeable and not t.sleeper_nodes.flags.writeable
    assert isinstance(mapped.rail_nodes.base, np.ndarray | memoryview)  # a view of the file
    np.testing.assert_array_equal(mapped.rail_nodes, cached.rail_nodes)
    pos = np.arange(25) * 24.0 * 1e-4
    for name in ("rail_matrix", "sleeper_matrix"):
        want = getattr(cached, name)(pos, 0.0, 24.0, 101)
        np.testing.assert_array_equal(getattr(mapped, name)(pos, 0.0, 24.0, 101), want)
        assert np.isfinite(want).all()
    from wheelrail_ros.model import _green_kernels as kernels

    if kernels.HAVE_NUMBA:  # one signature per kernel: the mapped table compiled nothing new
        assert len(kernels._rail_rows.signatures) == 1
        assert len(kernels._sleeper_rows.signatures) == 1


def test_new_dt_resampled_from_a_cached_table(track, tmp_path, monkeypatch):
    # A table at a new dt is resampled (20-point Lagrange in t) from the cached one at
    # another dt: the same band-limited functions, to round-off of the Filon rule.
    fine = {**CHEAP, "dt": 5e-5}  # fmax dt = 0.05: fine enough to resample
    gt.green_table(track, reach=0.6, cache_dir=tmp_path, **fine)
    calls = []
    real = gt._to_table
    monkeypatch.setattr(gt, "_to_table", lambda *a, **k: calls.append(1) or real(*a, **k))
    new = {**fine, "dt": 4e-5, "memory": 0.02}
    got = gt.green_table(track, reach=0.6, cache_dir=tmp_path, **new)
    assert calls == []  # not transformed: resampled
    ref = gt.compute_green_table(track, reach=1.2, **new)
    peak = np.abs(ref.rail_nodes).max()
    assert np.abs(got.rail_nodes - ref.rail_nodes).max() < 1e-12 * peak
    assert np.abs(got.sleeper_nodes - ref.sleeper_nodes).max() < 1e-12 * peak
    # Kept in memory, not written (resampled again next time: the same, bit for bit).
    assert len(list(tmp_path.glob("table-*.wrgm"))) == 1
    assert not got.rail_nodes.flags.writeable  # as a mapped table (one kernel signature)
    calls.clear()
    again = gt.green_table(track, reach=0.6, cache_dir=tmp_path, **new)
    assert calls == []
    np.testing.assert_array_equal(again.rail_nodes, got.rail_nodes)
    # A matrix at the new dt is within round-off too.
    settings = gm.GreenMatrixSettings(speed=15.0, **{**new, "memory": 0.01})
    a = gm.compute_green_matrix(track, settings, table=got)
    b = gm.compute_green_matrix(track, settings)
    assert np.abs(a.rail - b.rail).max() < 1e-12 * np.abs(b.rail).max()


def test_resampling_refused_or_checked(track, tmp_path, monkeypatch):
    # The cached table at 1e-4 s (fmax dt = 0.1) is too coarse to resample: transformed.
    gt.green_table(track, reach=0.6, cache_dir=tmp_path, **CHEAP)
    calls = []
    real = gt._to_table
    monkeypatch.setattr(gt, "_to_table", lambda *a, **k: calls.append(1) or real(*a, **k))
    gt.green_table(track, reach=0.6, cache_dir=tmp_path, **{**CHEAP, "dt": 5e-5})
    assert calls == [1]
    # Resampling that fails its check against the Filon rule falls back to it.
    monkeypatch.setattr(gt.time_table, "POINTS", 4)  # far too few samples
    t = gt.green_table(track, reach=0.6, cache_dir=tmp_path, **{**CHEAP, "dt": 4e-5})
    assert calls == [1, 1]
    ref = gt.compute_green_table(track, reach=1.2, **{**CHEAP, "dt": 4e-5})
    assert np.abs(t.rail_nodes - ref.rail_nodes).max() < 1e-13 * np.abs(ref.rail_nodes).max()


def test_kernels_compiled_ahead_equal_jit_and_need_no_numba(track, table, tmp_path, monkeypatch):
    # model/_aot_green compiles the JIT kernels' own source (serial, in threads over rows,
    # bay pairs or lags); each export against its JIT kernel on the same arguments.
    import subprocess
    import sys

    from wheelrail_ros.model import _aot_green
    from wheelrail_ros.model import _green_kernels as jit

    path, _ = _aot_green.build(tmp_path)
    assert path.is_file() and path.parent == tmp_path / "kernels"
    monkeypatch.setenv("WHEELRAIL_CACHE_DIR", str(tmp_path))
    assert _aot_green.kernel("rail_rows") is not jit._rail_rows
    import os

    before = os.environ.get("NUMBA_NUM_THREADS")
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")  # the JIT kernels' limit holds here too
    assert _aot_green.threads() == 1
    if before is None:  # as it was before numba reads its config again
        monkeypatch.delenv("NUMBA_NUM_THREADS")
    else:
        monkeypatch.setenv("NUMBA_NUM_THREADS", before)
    monkeypatch.setattr(_aot_green, "threads", lambda: 3)  # parts of unequal sizes
    nodes, weights = table._setup()
    pos = np.arange(250) * 0.0024
    for name, tab in (("rail_rows", table.rail_nodes), ("sleeper_rows", table.sleeper_nodes)):
        for offset, speed, grid in ((0.0, 24.0, True), (-0.37, 13.0, False)):
            args = (tab, nodes, weights, D, pos, offset, speed * table.dt, grid)
            want, got = np.empty((250, 201)), np.empty((250, 201))
            getattr(jit, f"_{name}")(*args, want)
            _aot_green.kernel(name)(*args, got)
            assert np.abs(got - want).max() <= 1e-14 * np.abs(want).max()
    empty = np.empty((0, 201))  # no rows: nothing to do, as for the JIT kernel
    _aot_green.kernel("rail_rows")(table.rail_nodes, nodes, weights, D, pos[:0], 0.0, 0.1, True,
                                   empty)  # fmt: skip
    # An argument of another type than exported (here not C-contiguous) goes to the JIT
    # kernel, never to the compiled one (whose unboxing checks only the item size).
    routed = []
    monkeypatch.setattr(_aot_green, "_jit", lambda name: lambda *a: routed.append(name))
    strided = np.empty((250, 402))[:, ::2]
    _aot_green.kernel("rail_rows")(*args, strided)
    _aot_green.kernel("rail_rows")(table.rail_nodes[:, :, ::-1], *args[1:], got)
    assert routed == ["rail_rows", "rail_rows"]
    monkeypatch.undo()
    monkeypatch.setenv("WHEELRAIL_CACHE_DIR", str(tmp_path))
    start, w = gt.time_table._stencils(1e-4, 8e-5, 200)
    src = np.ascontiguousarray(table.rail_nodes).reshape(3, 201, -1)
    want, got = np.empty((3, 200, 100)), np.empty((3, 200, 100))
    jit._resample_lags(src, start[:150], w[:150], want)
    _aot_green.kernel("resample_lags")(src, start[:150], w[:150], got)
    np.testing.assert_array_equal(got[:, :150], want[:, :150])
    f = impulse.frequency_grid(1000.0, 4.0)
    monkeypatch.setenv("WHEELRAIL_AOT", "0")
    ref = impulse.filon_matrix(f, 1e-4, 60, first=3)
    monkeypatch.setenv("WHEELRAIL_AOT", "1")
    np.testing.assert_array_equal(impulse.filon_matrix(f, 1e-4, 60, first=3), ref)
    # A new dt (resampled) and a new speed on a cached track in a fresh process of the
    # installed package: no numba imported, the matrices those of the JIT path.
    fine = {**CHEAP, "dt": 5e-5}
    gt.green_table(track, reach=0.6, cache_dir=tmp_path, **fine)
    new = gm.GreenMatrixSettings(speed=15.0, **{**fine, "dt": 4e-5, "memory": 0.01})
    code = (
        "import sys, numpy as np\n"
        "from wheelrail_ros.model import green_matrix as gm, parameters\n"
        "track = parameters.load('uic60').track\n"
        f"s = gm.{new!r}\n"
        "m, _ = gm.cached_green_matrix(track, s)\n"
        "np.save(sys.argv[1], np.stack([m.rail, m.sleeper]))\n"
        "print('numba' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "m.npy")], text=True,
                         capture_output=True, check=True, cwd=tmp_path)  # fmt: skip
    assert out.stdout.split() == ["False"], out.stderr
    got = np.load(tmp_path / "m.npy")
    monkeypatch.setenv("WHEELRAIL_AOT", "0")
    ref = gm.compute_green_matrix(track, new)
    assert np.abs(got[0] - ref.rail).max() <= 1e-12 * np.abs(ref.rail).max()
    assert np.abs(got[1] - ref.sleeper).max() <= 1e-12 * np.abs(ref.sleeper).max()
