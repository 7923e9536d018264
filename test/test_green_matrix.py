"""The track Green matrix of section 4 (eqs. 31-34), its file format and its cache.

Most tests use a CHEAP matrix (24 m/s, dt = 0.1 ms: N_g = 250 rows; memory
20 ms: N_t = 201 lags; band limit 1000 Hz, df 4 Hz, 10 nodes), which costs
about 0.3-0.5 s, instead of the default 1000 x 4001 matrix (~12 s). Measured
numbers quoted in comments come from runs of these functions.
"""

from __future__ import annotations

import dataclasses
import json
import mmap
import os
import shutil
import zipfile

import numpy as np
import pytest

from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import impulse, parameters
from wheelrail_ros.model import matrix_file as mf
from wheelrail_ros.model.track import PeriodicTrack

CHEAP = gm.GreenMatrixSettings(speed=24, dt=1e-4, memory=0.02, fmax_hz=1000, df_hz=4, nodes=10)
D = 0.6


@pytest.fixture(scope="module")
def track():
    return parameters.load("uic60").track


@pytest.fixture(scope="module")
def cheap(track):
    return gm.compute_green_matrix(track, CHEAP)


@pytest.fixture(scope="module")
def cheap_file(cheap, tmp_path_factory):
    path = tmp_path_factory.mktemp("green") / "cheap.wrgm"
    cheap.save(path)
    return path


def _direct(track, settings, i, j, sleeper=False):
    """real_green_function at entries (i, j) of the matrix, computed one by one."""
    v, dt = settings.speed, settings.dt
    i, j = np.asarray(i), np.asarray(j)
    x = i * v * dt
    xi = x - v * j * dt
    t = j * dt
    if sleeper:
        near = np.where(i >= round(D / (v * dt)) / 2, D, 0.0)
        g = impulse.real_green_function(
            track, near, xi, t, sleeper=True, fmax_hz=settings.fmax_hz, df_hz=settings.df_hz
        )
    else:
        g = impulse.real_green_function(
            track, x, xi, t, fmax_hz=settings.fmax_hz, df_hz=settings.df_hz
        )
    return np.diagonal(g)  # g[k, k]: time t_k at entry k


# ------------------------------------------------------------------ the matrix


def test_cheap_shape(track, cheap):
    assert cheap.rail.shape == cheap.sleeper.shape == (250, 201)
    assert (cheap.n_positions, cheap.n_lags) == (250, 201)
    np.testing.assert_allclose(cheap.positions, np.arange(250) * 24 * 1e-4)
    np.testing.assert_allclose(cheap.lags, np.arange(201) * 1e-4)
    assert cheap.rail.dtype == cheap.sleeper.dtype == np.float64
    assert np.all(np.isfinite(cheap.rail)) and np.all(np.isfinite(cheap.sleeper))


def test_default_shape_without_computing(track):
    # The paper's matrix: 24 m/s, 25 us, 0.1 s -> 1000 x 4001 (32 MB per matrix).
    assert gm.GreenMatrixSettings().shape(D) == (1000, 4001)
    assert gm.GreenMatrixSettings(speed=12).shape(D) == (2000, 4001)


def test_rail_entries_equal_direct_green_function(track, cheap):
    # Measured: max error 1.4e-6 of the peak at 30 random entries (nodes 10,
    # band limit 1000 Hz); the author measured 5.3e-5 (nodes 12) and 1.1e-7
    # (nodes 16) with the default band limit.
    rng = np.random.default_rng(1)
    i = rng.integers(0, cheap.n_positions, 40)
    j = rng.integers(0, cheap.n_lags, 40)
    i[:4], j[:4] = [0, 249, 125, 1], [0, 0, 200, 57]  # corners and a first-bay lag
    exact = _direct(track, CHEAP, i, j)
    peak = np.abs(cheap.rail).max()
    assert np.abs(cheap.rail[i, j] - exact).max() < 2e-5 * peak


def test_row_zero_is_exact_above_sleeper(track, cheap):
    # Row 0 (x = 0, above a sleeper) is a Chebyshev-Lobatto node: no interpolation
    # in x. Measured 1.2e-9 of the peak against the directly computed values.
    exact = _direct(track, CHEAP, np.zeros(cheap.n_lags, int), np.arange(cheap.n_lags))
    assert np.abs(cheap.rail[0] - exact).max() < 1e-7 * np.abs(cheap.rail).max()
    # Periodicity (eq. 34): the contact point at x = d is row 0 again.
    lag = np.arange(cheap.n_lags)
    shifted = impulse.real_green_function(
        track, np.full(lag.size, D), D - 24 * lag * 1e-4, lag * 1e-4, fmax_hz=1000, df_hz=4
    )
    np.testing.assert_allclose(np.diagonal(shifted), exact, rtol=0, atol=1e-9 * exact.max())


def test_sleeper_entries_equal_direct_green_function(track, cheap):
    # Measured 1e-10 of the peak: the sleeper is at a node, only xi is interpolated.
    rng = np.random.default_rng(2)
    i = rng.integers(0, cheap.n_positions, 40)
    j = rng.integers(0, cheap.n_lags, 40)
    i[:4], j[:4] = [0, 124, 125, 249], [0, 3, 3, 200]  # either side of the mid-span switch
    exact = _direct(track, CHEAP, i, j, sleeper=True)
    assert np.abs(cheap.sleeper[i, j] - exact).max() < 1e-6 * np.abs(cheap.sleeper).max()


def test_drive_point_lag_zero(track, cheap):
    # Lag 0 is the drive point g(x, x, 0) for every row: equal above both sleepers.
    exact = impulse.real_green_function(track, cheap.positions, cheap.positions, [0.0], **_f())
    np.testing.assert_allclose(cheap.rail[:, 0], exact[0], rtol=0, atol=2e-5 * exact.max())


def _f(settings=CHEAP):
    return {"fmax_hz": settings.fmax_hz, "df_hz": settings.df_hz}


def test_static_moving_load(track):
    # A slowly moving unit load: the time integral of row i is the static
    # deflection under the load. Eq. (40) with a constant force is the
    # trapezoid rule in the lag (half weight at lag 0 and at T). Measured
    # (trapezoid vs PeriodicTrack at 0 Hz, max over the rows):
    #   2.4 m/s, dt 1 ms, T 0.4 s, band 400 Hz: 1.7e-4
    #   6 m/s, dt 0.1 ms, T 0.1 s, band 1000 Hz: 4.3e-4
    #   24 m/s, dt 0.1 ms, T 0.1 s: 2.8e-3 (the moving load is no longer static),
    #   24 m/s, T 0.02 s: 2.9e-2 (memory too short).
    # The plain sum_j rail[i, j] dt overshoots by 0.5 g(x, x, 0) dt: 3.8 % at dt 0.1 ms,
    # 29 % at dt 1 ms.
    settings = gm.GreenMatrixSettings(
        speed=2.4, dt=1e-3, memory=0.4, fmax_hz=400, df_hz=1, nodes=10
    )
    m = gm.compute_green_matrix(track, settings)
    assert m.rail.shape == (250, 401)
    static = PeriodicTrack(track, [0.0]).rail_response(m.positions, m.positions)[0, :, 1].real
    dt = settings.dt
    rect = m.rail.sum(axis=1) * dt
    trap = rect - 0.5 * dt * (m.rail[:, 0] + m.rail[:, -1])
    assert np.abs(trap / static - 1).max() < 1e-3
    # The rectangle sum's bias is half the lag-0 term, nothing else.
    np.testing.assert_allclose(rect - trap, 0.5 * dt * (m.rail[:, 0] + m.rail[:, -1]))
    assert np.abs(rect / static - 1).max() > 0.1
    # Static deflection is larger at mid span than above the sleeper, as the matrix shows.
    assert trap[125] > trap[0]


def test_memory_matters_for_statics(track, cheap):
    # The cheap matrix (T = 20 ms) misses the slow tail: its trapezoid sums are
    # off by up to 3 %, against 0.3 % with T = 0.1 s (the 24 m/s moving-load
    # effect). A check that the tail of the memory carries the static deflection.
    long = gm.compute_green_matrix(track, dataclasses.replace(CHEAP, memory=0.1))
    static = PeriodicTrack(track, [0.0]).rail_response(long.positions, long.positions)
    static = static[0, :, 1].real

    def trap(m):
        return CHEAP.dt * (m.rail.sum(axis=1) - 0.5 * (m.rail[:, 0] + m.rail[:, -1]))

    peak = np.abs(cheap.rail).max()  # the same lags, to round-off (BLAS blocks by shape)
    np.testing.assert_allclose(long.rail[:, : cheap.n_lags], cheap.rail, rtol=0, atol=1e-13 * peak)
    assert np.abs(trap(long) / static - 1).max() < 5e-3
    assert np.abs(trap(cheap) / static - 1).max() > 1e-2


def test_progress_callback(track):
    calls = []
    gm.compute_green_matrix(
        track,
        dataclasses.replace(CHEAP, memory=0.002),
        progress=lambda stage, fraction: calls.append((stage, fraction)),
    )
    fractions = [f for _, f in calls]
    assert calls[0] == ("receptance", 0.0) and calls[-1] == ("done", 1.0)
    assert fractions == sorted(fractions) and all(0.0 <= f <= 1.0 for f in fractions)
    assert {"rail", "sleeper"} <= {s for s, _ in calls}


# ------------------------------------------------------------------ settings


@pytest.mark.parametrize(
    "kw",
    [
        {"speed": -24},
        {"speed": 0},
        {"dt": float("nan")},
        {"memory": 0.10001},
        {"fmax_hz": 20000.0},
        {"nodes": 3},
        {"nodes": 10.5},
        {"speed": True},
        {"df_hz": "2"},
    ],
    ids=["negative-speed", "zero-speed", "nan-dt", "memory", "nyquist", "nodes", "nodes-float",
         "bool", "string"],
)  # fmt: skip
def test_settings_refused(kw):
    with pytest.raises(parameters.ParameterError):
        gm.GreenMatrixSettings(**kw)


def test_non_whole_rows_refused():
    settings = gm.GreenMatrixSettings(dt=3.2e-5, memory=0.1)  # d/(V dt) = 781.25
    with pytest.raises(parameters.ParameterError, match="whole"):
        settings.shape(D)


# ------------------------------------------------------------------ the file


def test_round_trip_is_mapped(track, cheap, cheap_file):
    loaded = gm.load_green_matrix(cheap_file, track, CHEAP)
    np.testing.assert_array_equal(loaded.rail, cheap.rail)
    np.testing.assert_array_equal(loaded.sleeper, cheap.sleeper)
    assert loaded.settings == CHEAP and loaded.track == track
    # The arrays are read-only views of the mapped file, not copies.
    for a in (loaded.rail, loaded.sleeper):
        root = a
        while isinstance(root, np.ndarray):
            root = root.base
        assert isinstance(getattr(root, "obj", root), mmap.mmap) and not a.flags.writeable
        assert a.dtype == np.dtype("<f8") and a.flags.c_contiguous
    # Without the expected values, the file alone is enough.
    alone = gm.load_green_matrix(cheap_file)
    assert alone.settings == CHEAP and alone.rail.shape == (250, 201)


def test_v2_layout_raw_aligned_and_loadable_without_this_package(cheap, cheap_file):
    raw = cheap_file.read_bytes()
    assert raw[:8] == mf.MAGIC
    meta = _header(cheap_file)
    assert meta["format"] == gm.FORMAT_NAME and meta["version"] == 2
    assert meta["shape"] == [250, 201] and meta["settings"]["nodes"] == 10
    assert meta["settings_sha256"] == gm.settings_hash(cheap.track, CHEAP)
    assert meta["file_size"] == len(raw)
    for name in ("rail", "sleeper"):
        spec = meta["arrays"][name]
        assert spec["offset"] % 4096 == 0 and spec["dtype"] == "<f8"
        plain = np.memmap(cheap_file, dtype="<f8", mode="r", offset=spec["offset"],
                          shape=tuple(spec["shape"]))  # fmt: skip
        np.testing.assert_array_equal(plain, getattr(cheap, name))


def _header(path):
    raw = path.read_bytes()
    length = int.from_bytes(raw[8:16], "little")
    return json.loads(raw[48 : 48 + length])


def _forge(src, dst, edit):
    """Rewrite a v2 file with an edited header, every checksum recomputed (a careful forger)."""
    meta = _header(src)
    arrays = {k: np.array(v) for k, v in mf.read_v2(src, what="x", format_name=meta["format"],
              versions=(meta["version"],), recompute="").__getitem__(1).items()}  # fmt: skip
    for key in ("arrays", "content_sha256", "file_size"):
        del meta[key]
    edit(meta, arrays)
    mf.write_v2(dst, meta, arrays)


def _refused(path, *patterns, **kw):
    with pytest.raises(gm.GreenMatrixFileError) as info:
        gm.load_green_matrix(path, **kw)
    message = str(info.value)
    assert str(path) in message, message
    for pattern in patterns:
        assert pattern in message, message
    return message


def test_refuses_missing_truncated_random_empty(cheap_file, tmp_path):
    _refused(tmp_path / "nothing.wrgm", "no such file")
    data = cheap_file.read_bytes()
    for name, content in [("header.wrgm", data[:40]), ("half.wrgm", data[: len(data) // 2]),
                          ("tail.wrgm", data[:-1]), ("empty.wrgm", b""),
                          ("random.wrgm", np.random.default_rng(0).bytes(100_000))]:  # fmt: skip
        (tmp_path / name).write_bytes(content)
        _refused(tmp_path / name, "truncated or corrupt")


def test_refuses_flipped_bits(cheap_file, tmp_path):
    data = cheap_file.read_bytes()
    meta = _header(cheap_file)
    spots = {"header": 100, "rail": meta["arrays"]["rail"]["offset"] + 8 * 4321 + 3,
             "sleeper": meta["arrays"]["sleeper"]["offset"] + 8 * 17}  # fmt: skip
    for where, at in spots.items():
        flipped = bytearray(data)
        flipped[at] ^= 0x10
        path = tmp_path / f"{where}.wrgm"
        path.write_bytes(bytes(flipped))
        _refused(path, "does not match its" if where == "header" else "corrupt")


def test_content_check_once_then_again_after_a_write(cheap, tmp_path, monkeypatch):
    monkeypatch.setenv("WHEELRAIL_CACHE_DIR", str(tmp_path / "cache"))
    calls = []
    real = mf.content_sha256
    monkeypatch.setattr(mf, "content_sha256", lambda a: calls.append(1) or real(a))
    written = tmp_path / "written.wrgm"
    cheap.save(written)
    assert len(calls) == 1  # the writer's checksum ...
    gm.load_green_matrix(written)
    assert len(calls) == 1  # ... is recorded: the first load does not read it all again
    path = tmp_path / "m.wrgm"
    shutil.copyfile(written, path)  # another file (inode): not verified yet
    calls.clear()
    gm.load_green_matrix(path)
    gm.load_green_matrix(path)
    assert len(calls) == 1  # verified once, recorded
    gm.load_green_matrix(path, verify="always")
    assert len(calls) == 2
    # A bit flipped in place (same size, mtime set back): the ctime moved, so it is checked.
    st = path.stat()
    meta = _header(path)
    with open(path, "r+b") as fh:
        fh.seek(meta["arrays"]["rail"]["offset"] + 8 * 999)
        byte = fh.read(1)
        fh.seek(-1, os.SEEK_CUR)
        fh.write(bytes([byte[0] ^ 1]))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    _refused(path, "matrix data does not match its checksum")


def test_refuses_forged_headers(cheap_file, tmp_path):
    cases = {
        "foreign file": lambda m, a: m.update(format="someone-else/matrix"),
        "format version 3": lambda m, a: m.update(version=3),
        "parameters do not match their hash": lambda m, a: m["settings"].update(speed=30.0),
        "track parameters do not match their hash": lambda m, a: m["track"]["pad"].update(
            stiffness_z=1.0),
        "missing rail or sleeper": lambda m, a: a.pop("sleeper"),
    }
    for i, (pattern, edit) in enumerate(cases.items()):
        _forge(cheap_file, tmp_path / f"f{i}.wrgm", edit)
        _refused(tmp_path / f"f{i}.wrgm", pattern)

    def speed_and_hash(meta, arrays):  # a forged speed with its hash: the shape gives it away
        meta["settings"]["speed"] = 30.0
        del meta["settings_sha256"]
        meta["settings_sha256"] = gm._sha256(json.dumps(meta, sort_keys=True).encode())

    _forge(cheap_file, tmp_path / "speed.wrgm", speed_and_hash)
    _refused(tmp_path / "speed.wrgm", "does not match its settings")


def test_refuses_other_track_as_stale(track, cheap_file):
    other = dataclasses.replace(
        track, pad=dataclasses.replace(track.pad, stiffness_z=1.01 * track.pad.stiffness_z)
    )
    _refused(cheap_file, "stale", "pad.stiffness_z", track=other)


@pytest.mark.parametrize(
    ("field", "value"), [("speed", 12.0), ("nodes", 12), ("df_hz", 2.0), ("memory", 0.01)]
)
def test_refuses_other_settings_as_stale(track, cheap_file, field, value):
    other = dataclasses.replace(CHEAP, **{field: value})
    _refused(cheap_file, "stale", field, track=track, settings=other)


def test_save_is_atomic_and_leaves_no_temporaries(cheap, tmp_path):
    path = tmp_path / "m.wrgm"
    cheap.save(path)
    cheap.save(path)  # overwrite
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.wrgm"]
    gm.load_green_matrix(path, cheap.track, CHEAP)


# ------------------------------------------------------------------ version 1


@pytest.fixture(scope="module")
def v1_file(cheap, tmp_path_factory):
    path = tmp_path_factory.mktemp("v1") / "cheap.npz"
    cheap.save(path, version=1)
    return path


def test_v1_still_loads(track, cheap, v1_file):
    with np.load(v1_file, allow_pickle=False) as npz:
        assert set(npz.files) == {
            "metadata_json", "metadata_sha256", "content_sha256", "rail", "sleeper",
        }  # fmt: skip
        assert json.loads(str(npz["metadata_json"]))["version"] == 1
    loaded = gm.load_green_matrix(v1_file, track, CHEAP)
    np.testing.assert_array_equal(loaded.rail, cheap.rail)
    np.testing.assert_array_equal(loaded.sleeper, cheap.sleeper)


def _rewrite(src, dst, **changes):
    """Copy a v1 npz, replacing some members (hashes are NOT updated unless given)."""
    with np.load(src, allow_pickle=False) as npz:
        members = {k: npz[k] for k in npz.files}
    members.update(changes)
    np.savez(dst, **members)


def test_v1_refusals(cheap, v1_file, tmp_path):
    np.savez(tmp_path / "foreign.npz", rail=np.zeros((3, 3)))
    _refused(tmp_path / "foreign.npz", "not a wheelrail_ros Green matrix", "metadata_json")
    with np.load(v1_file) as npz:
        meta = json.loads(str(npz["metadata_json"]))
    meta["format"] = "someone-else/matrix"
    text = json.dumps(meta, sort_keys=True)
    _rewrite(v1_file, tmp_path / "format.npz", metadata_json=np.array(text),
             metadata_sha256=np.array(gm._sha256(text.encode())))  # fmt: skip
    _refused(tmp_path / "format.npz", "foreign file")
    rail = cheap.rail.copy()
    rail[17, 33] *= 1.0 + 1e-12
    _rewrite(v1_file, tmp_path / "content.npz", rail=rail)
    _refused(tmp_path / "content.npz", "matrix data does not match its hash")
    # Bytes flipped in the stored array, in place: the zip CRC or the content hash.
    data = bytearray(v1_file.read_bytes())
    with zipfile.ZipFile(v1_file) as z:
        info = z.getinfo("rail.npy")
    middle = info.header_offset + 30 + len(info.filename) + len(info.extra) + info.file_size // 2
    data[middle : middle + 8] = bytes(b ^ 0xFF for b in data[middle : middle + 8])
    (tmp_path / "flipped.npz").write_bytes(bytes(data))
    _refused(tmp_path / "flipped.npz", "corrupt")


# ------------------------------------------------------------------ the cache


def test_default_cache_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("WHEELRAIL_CACHE_DIR", str(tmp_path / "w"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert gm.default_cache_dir() == tmp_path / "w"
    monkeypatch.delenv("WHEELRAIL_CACHE_DIR")
    assert gm.default_cache_dir() == tmp_path / "x" / "wheelrail_ros"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "h"))
    assert gm.default_cache_dir() == tmp_path / "h" / ".cache" / "wheelrail_ros"


def test_settings_hash_identifies_track_and_settings(track):
    h = gm.settings_hash(track, CHEAP)
    assert h == gm.settings_hash(track, dataclasses.replace(CHEAP))
    assert h != gm.settings_hash(track, dataclasses.replace(CHEAP, nodes=11))
    other = dataclasses.replace(track, ballast=dataclasses.replace(track.ballast))
    assert h == gm.settings_hash(other, CHEAP)


def test_cache_computes_once_then_reuses(track, monkeypatch, tmp_path):
    monkeypatch.setenv("WHEELRAIL_CACHE_DIR", str(tmp_path / "cache"))
    calls = []

    def progress(stage, fraction):
        calls.append(stage)

    first, path = gm.cached_green_matrix(track, CHEAP, progress=progress)
    assert path.parent == tmp_path / "cache" and path.is_file()
    assert calls, "the first call computes"
    mtime = path.stat().st_mtime_ns
    calls.clear()
    second, path2 = gm.cached_green_matrix(track, CHEAP, progress=progress)
    assert path2 == path and calls == []  # loaded, not computed
    assert path.stat().st_mtime_ns == mtime
    np.testing.assert_array_equal(second.rail, first.rail)
    # Other settings: another file, next to the first.
    _, path3 = gm.cached_green_matrix(track, dataclasses.replace(CHEAP, memory=0.002))
    assert path3 != path and path3.parent == path.parent


def test_cache_recomputes_a_corrupt_file(track, tmp_path):
    first, path = gm.cached_green_matrix(track, CHEAP, cache_dir=tmp_path)
    # The matrix maps its file (as a loaded one does): copy it before cutting the file.
    want = np.array(first.rail)
    del first
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    calls = []
    again, path2 = gm.cached_green_matrix(
        track, CHEAP, cache_dir=tmp_path, progress=lambda s, f: calls.append(s)
    )
    assert path2 == path and calls  # recomputed
    np.testing.assert_array_equal(again.rail, want)
    gm.load_green_matrix(path, track, CHEAP)  # and the file is whole again
    assert os.path.getsize(path) == len(data)


def test_saved_file_respects_umask(cheap, tmp_path):
    old = os.umask(0o022)
    try:
        path = tmp_path / "mode.wrgm"
        cheap.save(path)
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o644


# ------------------------------------------------------------------ cross matrices (issue 16)


def _save_vehicle_v1(vehicle, path):
    """The previous release's separate vehicle file (format vehicle-green v1), as it wrote it."""
    meta = {k: v for k, v in vehicle.metadata().items() if k not in ("settings_sha256", "vehicle")}
    section = vehicle.metadata()["vehicle"]
    meta.update(format="wheelrail_ros/vehicle-green", version=1, offsets=section["offsets"],
                reach_m=section["reach_m"], keys=section["keys"],
                pair_index=section["pair_index"], pair_shift=section["pair_shift"],
                dropped_max_abs=section["dropped_max_abs"])  # fmt: skip
    text = json.dumps(meta, sort_keys=True)
    arrays = {f"matrix_{q}": m for q, m in enumerate(vehicle.matrices)}
    digest = gm._sha256(text.encode())
    np.savez(path, metadata_json=np.array(text), metadata_sha256=np.array(digest),
             content_sha256=np.array(gm._content_hash(arrays)), **arrays)  # fmt: skip


def test_cross_matrices_in_v2_equal_the_v1_vehicle_file(track, cheap, tmp_path):
    from wheelrail_ros.model import vehicle_green as vg

    vehicle = vg.compute_vehicle_green(cheap, (0.0, 0.61), cache_dir=tmp_path / "c")
    assert len(vehicle.matrices) == 4  # (0, 0), (0, 0.61), (e, -0.61), (e, 0): off the step grid
    v2, v1 = tmp_path / "bogie.wrgm", tmp_path / "bogie-v1.npz"
    vehicle.save(v2)
    _save_vehicle_v1(vehicle, v1)
    new = vg.load_vehicle_green(v2, track, CHEAP, (0.0, 0.61))
    old = vg.load_vehicle_green(v1, track, CHEAP, (0.0, 0.61))
    assert old.sleeper is None and new.keys == old.keys == vehicle.keys
    for a, b in zip(new.matrices, old.matrices, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(new.pair_index, old.pair_index)
    # The same file is the single-wheel Green matrix too.
    single = gm.load_green_matrix(v2, track, CHEAP)
    np.testing.assert_array_equal(single.rail, cheap.rail)
    np.testing.assert_array_equal(single.sleeper, cheap.sleeper)
    # Offsets edited in the header (its hash recomputed) are refused by name.

    def edit(meta, arrays):
        meta["vehicle"]["offsets"] = [0.0, 0.62]
    _forge(v2, tmp_path / "forged.wrgm", edit)
    with pytest.raises(gm.GreenMatrixFileError, match="wheel offsets do not match their hash"):
        vg.load_vehicle_green(tmp_path / "forged.wrgm")


def test_cached_matrix_is_written_in_place_as_save_writes_it(track, cheap, tmp_path):
    # cached_green_matrix assembles into the mapped file (matrix_file.create_v2): the same
    # bytes as GreenMatrix.save of the matrix, read-only like a loaded one, verified once.
    matrix, path = gm.cached_green_matrix(track, CHEAP, cache_dir=tmp_path)
    assert not matrix.rail.flags.writeable and not matrix.sleeper.flags.writeable
    np.testing.assert_array_equal(matrix.rail, cheap.rail)
    np.testing.assert_array_equal(matrix.sleeper, cheap.sleeper)
    saved = tmp_path / "saved.wrgm"
    matrix.save(saved)
    assert path.read_bytes() == saved.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".tmp") == []


def test_in_place_writer_leaves_nothing_on_error(tmp_path):
    path = tmp_path / "m.wrgm"
    with pytest.raises(RuntimeError, match="boom"), mf.create_v2(
        path, {"format": "x", "version": 2}, {"a": ((3, 4), np.float64)}
    ) as arrays:  # fmt: skip
        arrays["a"][:] = 1.0
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    with mf.create_v2(path, {"format": "x", "version": 2}, {"a": ((3, 4), "<i4")}) as arrays:
        arrays["a"][:] = np.arange(12).reshape(3, 4)
    meta, read = mf.read_v2(path, what="test file", format_name="x", versions=(2,),
                            recompute="")  # fmt: skip
    np.testing.assert_array_equal(read["a"], np.arange(12).reshape(3, 4))
    assert mf.read_header(path) == meta
