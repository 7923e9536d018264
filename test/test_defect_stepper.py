"""Support defects in the time domain: the one stepper with defect unknowns (DefectRows).

Cheap matrices throughout (coarse dt, short memory, low band): the checks are of
the method (exactness, statics, convergence), not of the default accuracy.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wheelrail_ros.model import defect_rows, defect_sources, defects, green_table, parameters
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import vehicle_green as vg
from wheelrail_ros.model.vehicle_stepper import VehicleStepper

MODEL = parameters.preset("uic60")
TRACK = MODEL.track
P0 = MODEL.wheel.static_load


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    return tmp_path_factory.mktemp("defect-cache")


def _green(cache, speed: float, dt: float, memory: float, fmax: float, nodes: int = 8):  # noqa: ANN001, ANN202
    settings = gm.GreenMatrixSettings(speed=speed, dt=dt, memory=memory, fmax_hz=fmax, nodes=nodes)
    green, _ = gm.cached_green_matrix(TRACK, settings, cache_dir=cache)
    return vg.single_wheel(green)


def _run(green, dfs, n_steps, start, zone=6.0, cache=None, initial="preloaded"):  # noqa: ANN001, ANN202
    if not dfs:
        s = VehicleStepper(green, MODEL.wheel, MODEL.contact, start=start, initial=initial)
        return s, s.advance(n_steps), None
    rows = defect_rows.DefectRows.for_green(green, TRACK, dfs, zone=zone, cache_dir=cache)
    s = VehicleStepper(rows, MODEL.wheel, MODEL.contact, start=start, initial=initial,
                       laws=rows.laws)  # fmt: skip
    return s, s.advance(n_steps), rows


def test_one_d_tables_equal_the_green_table(cache) -> None:  # noqa: ANN001
    """The 1-D sleeper tables and the constant rows are the Green table's values."""
    dt, n_lags = 2e-4, 51
    rail, sleeper = defect_sources.sleeper_tables(TRACK, 1000.0, 4.0, dt, n_lags, 8, 3)
    table = green_table.compute_green_table(TRACK, dt, 0.01, 1000.0, 4.0, 8, 1.8)
    el = defect_sources.elementary_green(TRACK, [0, -2], 1000.0, 4.0, dt, n_lags)
    m = np.arange(n_lags)
    peak = np.abs(table.rail(0.0, 0.0, m)).max()
    nodes = green_table.lobatto(8, 0.6)
    for q, b in ((1, 3), (2, 5), (3, 0)):
        xi = nodes[b] - q * 0.6
        assert np.allclose(rail[q - 1, :, b], table.rail(0.0, xi, m), rtol=0, atol=1e-12 * peak)
        assert np.allclose(sleeper[q - 1, :, b], table.sleeper(0, xi, m), atol=1e-12 * peak)
    # rail 0 <- rail -1.2, sleeper 0 <- rail -1.2, and reciprocity rail <- sleeper
    assert np.allclose(el[0, 2], table.rail(0.0, -1.2, m), atol=1e-12 * peak)
    assert np.allclose(el[1, 2], table.sleeper(0, -1.2, m), atol=1e-12 * peak)
    assert np.allclose(el[2, 1], el[1, 2], atol=1e-14 * peak)


def test_regular_overrides_equal_the_periodic_run(cache) -> None:  # noqa: ANN001
    """Every override at its regular value: the periodic path to 1e-12."""
    green = _green(cache, 24.0, 2e-4, 0.02, 2000.0)
    p, b = TRACK.pad, TRACK.ballast
    same = [
        defects.Defect(0.0, {"ballast.stiffness_z": TRACK.ballast.stiffness_z,
                             "ballast.damping_z": TRACK.ballast.damping_z,
                             "pad.stiffness_z": p.stiffness_z, "pad.damping_z": p.damping_z}),
        defects.Defect(0.6, {"pad.stiffness_z": p.stiffness_z}),
        defects.Defect(1.8, {"ballast.damping_z": b.damping_z}),
    ]  # fmt: skip
    n = 500  # 2.4 m: the wheel passes all three sleepers
    _, ref, _ = _run(green, [], n, -0.6)
    _, out, rows = _run(green, same, n, -0.6, cache=cache)
    assert rows.n_sources == 4
    assert np.abs(out["force"][:, 0] - ref["force"][:, 0]).max() < 1e-12 * P0
    w = np.abs(ref["rail_displacement"][:, 0]).max()
    assert np.abs(out["rail_displacement"][:, 0] - ref["rail_displacement"][:, 0]).max() < 1e-12 * w
    assert np.all(rows.receivers(out)["correction_force"] == 0.0)


def test_slow_wheel_over_voids_is_the_static_solution(cache) -> None:  # noqa: ANN001
    """At 1.2 m/s the rail and sleeper follow the static defective track (frequency domain)."""
    green = _green(cache, 1.2, 5e-4, 0.3, 500.0, nodes=10)
    one = [defects.Defect.voided(0.0)]
    two = [*one, defects.Defect.voided(-0.6)]
    for dfs in (one, two):
        s, out, rows = _run(green, dfs, 3000, -1.2, cache=cache)
        x, w, p = out["position"][:, 0], out["rail_displacement"][:, 0], out["force"][:, 0]
        pick = slice(None, None, 60)
        ref = defects.receptance(TRACK, [0.0], x[pick], x[pick], dfs)[0].real * p[pick]
        assert np.abs(w[pick] - ref).max() < 2e-3 * np.abs(ref).max()
        z = rows.receivers(out)["sleeper_displacement"][:, -1]  # the void at 0 (sorted last)
        zref = defects.sleeper_receptance(TRACK, [0.0], x[pick], 0, dfs)[0].real * p[pick]
        assert np.abs(z[pick] - zref).max() < 2e-3 * np.abs(zref).max()
        # the void softens the track: above it the rail goes 1.77x (one) or more down
        assert w.max() > 1.7 * P0 * defects.receptance(TRACK, [0.0], 0.0, 0.0)[0].real


def test_preloaded_start_above_a_void_is_static(cache) -> None:  # noqa: ANN001
    green = _green(cache, 1.2, 5e-4, 0.3, 500.0, nodes=10)
    dfs = [defects.Defect.voided(0.0)]
    s, _, _ = _run(green, dfs, 0, 0.0, cache=cache)
    ref = P0 * defects.receptance(TRACK, [0.0], 0.0, 0.0, dfs)[0].real
    assert abs(s.rail_displacement[0] - ref) < 2e-3 * ref


def test_gap_limits(cache) -> None:  # noqa: ANN001
    """A gap that never closes is a void; one of 1 nm is the regular track."""
    green = _green(cache, 24.0, 2e-4, 0.02, 2000.0)
    n = 400
    _, void, _ = _run(green, [defects.Defect.voided(0.0)], n, -1.2, cache=cache)
    _, wide, _ = _run(green, [defects.Defect(0.0, gap=1.0)], n, -1.2, cache=cache)
    assert np.abs(wide["force"] - void["force"]).max() < 1e-9 * P0
    _, ref, _ = _run(green, [], n, -1.2)
    _, tiny, rows = _run(green, [defects.Defect(0.0, gap=1e-9)], n, -1.2, cache=cache)
    assert np.abs(tiny["force"][:, 0] - ref["force"][:, 0]).max() < 1e-5 * P0
    # a gap between: the sleeper closes it above the wheel and not far away
    _, mid, rows = _run(green, [defects.Defect(0.0, gap=4e-4)], n, -1.2, cache=cache)
    z = rows.receivers(mid)["sleeper_displacement"][:, 0]
    assert z.max() > 4e-4 and z[0] < 4e-4
    assert void["force"][:, 0].max() > mid["force"][:, 0].max() > ref["force"][:, 0].max()


def test_converges_in_dt(cache) -> None:  # noqa: ANN001
    """The defect's effect on the contact force converges as dt halves."""
    effects = {}
    for dt in (5e-4, 2.5e-4, 1.25e-4):
        green = _green(cache, 24.0, dt, 0.02, 800.0)
        n, k = round(0.08 / dt), round(5e-4 / dt)
        _, ref, _ = _run(green, [], n, -0.96)
        _, out, _ = _run(green, [defects.Defect.voided(0.0)], n, -0.96, cache=cache)
        effects[dt] = (out["force"][:, 0] - ref["force"][:, 0])[k - 1 :: k]
    size = np.abs(effects[1.25e-4]).max()
    e1 = np.abs(effects[5e-4] - effects[1.25e-4]).max()
    e2 = np.abs(effects[2.5e-4] - effects[1.25e-4]).max()
    print(f"void effect {size:.1f} N; error at 4 dt {e1:.2f} N, at 2 dt {e2:.2f} N")
    assert size > 500.0  # the void changes the force by kN
    # BDF2 rates: 323 and 24 N measured (backward differences: 332 and 49 N)
    assert e2 < 0.1 * e1 and e2 < 0.015 * size


def test_save_restore_keeps_the_rates(cache) -> None:  # noqa: ANN001
    """The laws' two past deflections are state: restoring mid-run repeats it bit for bit."""
    green = _green(cache, 24.0, 2e-4, 0.02, 2000.0)
    rows = defect_rows.DefectRows.for_green(green, TRACK, [defects.Defect.voided(0.0)],
                                            zone=3.0, cache_dir=cache)  # fmt: skip
    s = VehicleStepper(rows, MODEL.wheel, MODEL.contact, start=-0.48, initial="preloaded",
                       laws=rows.laws)  # fmt: skip
    s.advance(40)  # the wheel near the void: the sleeper moving fast
    state = s.save_state()
    first = s.advance(30)
    s.advance(5)
    s.restore_state(state)
    again = s.advance(30)
    assert np.abs(first["source_force"][:, 1]).max() > 1e3
    np.testing.assert_array_equal(again["source_force"], first["source_force"])


def test_converges_in_the_zone(cache) -> None:  # noqa: ANN001
    green = _green(cache, 24.0, 2e-4, 0.02, 2000.0)
    """Dropping wheel <-> sleeper interactions beyond the zone: the error falls with it."""
    n = 4000  # -9.6 m to +9.6 m
    zones = (2.4, 4.8, 7.2, 9.6)
    out = {z: _run(green, [defects.Defect.voided(0.0)], n, -9.6, zone=z, cache=cache)[1]
           for z in zones}  # fmt: skip
    _, periodic, _ = _run(green, [], n, -9.6)
    ref = out[9.6]["force"][:, 0]
    effect = np.abs(ref - periodic["force"][:, 0]).max()
    err = [np.abs(out[z]["force"][:, 0] - ref).max() for z in zones[:-1]]
    print(f"void effect {effect:.1f} N; zone 2.4, 4.8, 7.2 m vs 9.6 m: force error", err, "N")
    assert err[0] > 3 * err[1] > 9 * err[2]
    assert err[2] < 1e-2 * effect


def test_time_domain_refuses_other_overrides() -> None:
    for key in ("pad.stiffness_x", "sleeper.mass", "ballast.stiffness_x"):
        dft = defects.Defect(0.0, {key: 1e6})
        with pytest.raises(defects.DefectError, match=f"{key} is not supported in the time"):
            defect_sources.check_time_domain(TRACK, [dft])
    with pytest.raises(defects.DefectError, match="zone of influence"):
        defect_rows.DefectRows(None, TRACK, [defects.Defect.voided(0.0)], (1e-4, 1e3, 2.0, 11, 8),
                               zone=-1.0)  # fmt: skip


# --------------------------------------------------------------------------- command line

CHEAP = ["--dt", "2e-4", "--memory", "0.02", "--fmax", "2000", "--nodes", "8"]


@pytest.fixture(scope="module")
def script() -> str:
    here = Path(sys.executable).parent / "wheelrail"
    exe = str(here) if here.exists() else shutil.which("wheelrail")
    if exe is None:
        pytest.skip("`wheelrail` is not installed (run through ./scripts/test.sh)")
    return exe


def _cli(script, cache, cwd, *args):  # noqa: ANN001, ANN202
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update({"MPLBACKEND": "Agg", "WHEELRAIL_CACHE_DIR": str(cache)})
    return subprocess.run([script, *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)  # fmt: skip


def _one_error(proc) -> str:  # noqa: ANN001
    assert proc.returncode == 2, (proc.returncode, proc.stderr, proc.stdout[-300:])
    lines = proc.stderr.strip().splitlines()
    assert "Traceback" not in proc.stderr and len(lines) == 1, proc.stderr
    assert lines[0].startswith("wheelrail: error: ")
    return lines[0]


def test_cli_simulate_and_files(script, cache, tmp_path) -> None:  # noqa: ANN001
    """simulate/precompute --support-defect through the console script, files refused by name."""
    zone = ["--defect-zone", "3"]
    run = ["simulate", *CHEAP, *zone, "--duration", "0.05", "--start", "-0.96", "--json", "-q"]
    proc = _cli(script, cache, tmp_path, *run, "--support-defect", "0:voided")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    reg = json.loads(_cli(script, cache, tmp_path, *run).stdout)
    assert doc["support_defects"] == ["0:voided"] and doc["defect_zone_m"] == 3.0
    assert doc["track_sha256"] == defects.defects_hash(TRACK, [defects.Defect.voided(0.0)])
    assert doc["track_sha256"] != reg["track_sha256"]
    assert doc["rail_displacement_max_m"] > 1.5 * reg["rail_displacement_max_m"]
    assert doc["rail_displacement_mean_m"] > reg["rail_displacement_mean_m"]
    (src,) = doc["defect_sources"]
    assert src["kind"] == "ballast" and src["sleeper_displacement_max_m"] > 1e-3
    # the library run gives the same numbers
    green = _green(cache, 24.0, 2e-4, 0.02, 2000.0)
    _, out, rows = _run(green, [defects.Defect.voided(0.0)], 250, -0.96, zone=3.0, cache=cache)
    assert abs(out["force"][:, 0].max() - doc["peak_force_n"]) < 1e-6
    # files: a defective file for its defects only, a periodic one never for defects
    pre = ["precompute", *CHEAP, *zone, "-q"]
    assert _cli(script, cache, tmp_path, *pre, "--support-defect", "0:voided", "-o", "v.npz"
                ).returncode == 0  # fmt: skip
    assert _cli(script, cache, tmp_path, *pre, "-o", "p.npz").returncode == 0
    sim = ["simulate", "--duration", "0.05", "--start", "-0.96", "--json", "-q", *zone]
    ok = _cli(script, cache, tmp_path, *sim, "--green", "v.npz", "--support-defect", "0:voided")
    assert ok.returncode == 0 and json.loads(ok.stdout)["peak_force_n"] == doc["peak_force_n"]
    line = _one_error(_cli(script, cache, tmp_path, *sim, "--green", "p.npz",
                           "--support-defect", "0:voided"))  # fmt: skip
    assert "p.npz is a Green matrix of the periodic track" in line
    line = _one_error(_cli(script, cache, tmp_path, *sim, "--green", "v.npz"))
    assert "made for a track with support defects" in line
    line = _one_error(_cli(script, cache, tmp_path, *sim, "--green", "v.npz",
                           "--support-defect", "0.6:voided"))  # fmt: skip
    assert "made for the support defects 0:voided" in line


def test_cli_output_has_the_defect_sleepers_columns(script, cache, tmp_path) -> None:  # noqa: ANN001
    """-o carries each correction force and its receiver, named by sleeper, as the library."""
    dfs = ["--support-defect", "0:voided", "--support-defect", "0.6:pad.stiffness_z=2e7"]
    run = ["simulate", *CHEAP, "--defect-zone", "3", "--start", "-0.96", "-q", *dfs]
    assert _cli(script, cache, tmp_path, *run, "--duration", "0.05", "-o", "one.csv"
                ).returncode == 0  # fmt: skip
    with open(tmp_path / "one.csv") as fh:
        header = fh.readline().strip().split(",")
    table = np.loadtxt(tmp_path / "one.csv", delimiter=",", skiprows=1)
    names = ["defect_0m_ballast_correction_force_n", "defect_0m_sleeper_displacement_m",
             "defect_0.6m_pad_correction_force_n", "defect_0.6m_pad_compression_m"]
    assert header[-4:] == names and table.shape == (250, len(header))
    green = _green(cache, 24.0, 2e-4, 0.02, 2000.0)
    parsed = [defects.Defect.voided(0.0), defects.parse("0.6:pad.stiffness_z=2e7")]
    _, out, rows = _run(green, parsed, 250, -0.96, zone=3.0, cache=cache)
    r = rows.receivers(out)
    assert np.allclose(table[:, header.index("force_n")], out["force"][:, 0], rtol=1e-12)
    for k, (name, ref) in enumerate(zip(names, (r["correction_force"][:, 0],
                                               r["sleeper_displacement"][:, 0],
                                               r["correction_force"][:, 1],
                                               r["pad_compression"][:, 1]), strict=True)):
        assert np.allclose(table[:, header.index(name)], ref, rtol=1e-12, atol=0), name
        assert np.abs(ref).max() > (1e3 if k % 2 == 0 else 1e-5)  # the void carries kN, mm
    # several wheels (npz) and varying speed: the same columns beside the wheels'
    for extra, n_wheels in ((["--wheels", "0,2.5"], 2), (["--acceleration", "-10"], 1)):
        proc = _cli(script, cache, tmp_path, *run, "--duration", "0.02", *extra, "-o", "r.npz")
        assert proc.returncode == 0, proc.stderr
        with np.load(tmp_path / "r.npz", allow_pickle=False) as npz:
            assert set(names) <= set(npz.files)
            force = npz["force_n_0" if n_wheels == 2 else "force_n"]
            assert npz[names[0]].shape == force.shape == (100,)
            assert np.abs(npz[names[0]]).max() > 100.0


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (["0:pad.stiffness_x=1e6"], "pad.stiffness_x is not supported in the time domain"),
        (["0.3:voided"], "not at a sleeper"),
        (["0:voided", "--support-defect", "0:gap=1e-3"], "two support defects on the sleeper"),
        (["0:gap=0"], "gap must be > 0 m"),
        (["0:ballast.stiffness_z=-1"], "must be >= 0"),
        (["0:voided", "--defect-zone", "0"], "--defect-zone"),
        (["0:voided", "--defect-zone", "1e9"], "--defect-zone 1e+09: beyond 60 m"),
        (["0:voided", "--sleeper-displacement"], "not available with --support-defect"),
        (["2e6:voided"], "beyond +-1e+06 m"),
        (["x:voided"], "is not a number"),
    ],
)
def test_cli_hostile_defects(script, cache, tmp_path, spec, message) -> None:  # noqa: ANN001
    proc = _cli(script, cache, tmp_path, "simulate", *CHEAP, "--duration", "0.01", "-q",
                "--support-defect", *spec)  # fmt: skip
    assert message in _one_error(proc)


@pytest.mark.parametrize(
    "command",
    [["simulate", "--duration", "0.01"], ["simulate", "--duration", "0.01", "--wheels", "0,2.5"],
     ["simulate", "--duration", "0.01", "--acceleration", "-2"], ["precompute"]],
)
def test_cli_refuses_a_defect_between_sleepers_before_any_work(script, tmp_path, command) -> None:  # noqa: ANN001
    """0.3 m is no sleeper: one line, exit 2, and nothing computed (the cache stays empty)."""
    empty = tmp_path / "cache"
    empty.mkdir()
    proc = _cli(script, empty, tmp_path, *command, *CHEAP, "-q", "--support-defect", "0:voided",
                "--support-defect", "0.3:voided")  # fmt: skip
    line = _one_error(proc)
    assert "support defect at 0.3 m: not at a sleeper, a multiple of the bay d = 0.6 m" in line
    assert list(empty.iterdir()) == []


@pytest.mark.parametrize(
    "extra",
    [[], ["-p", "wheel_offsets:=[0.0, 2.5]"], ["-p", "speed_min:=20.0", "-p", "speed_max:=24.0"],
     ["-p", "green_matrix_file:=/nonexistent/void.npz"]],
)
def test_node_refuses_a_defect_between_sleepers_before_any_work(tmp_path, extra) -> None:  # noqa: ANN001
    """track_node: the same line (exit 1) before any matrix, even before a missing file."""
    pytest.importorskip("rclpy")
    from ament_index_python.packages import get_package_prefix

    exe = Path(get_package_prefix("wheelrail_ros")) / "lib" / "wheelrail_ros" / "track_node"
    env = {**os.environ, "WHEELRAIL_CACHE_DIR": str(tmp_path)}
    proc = subprocess.run([str(exe), "--ros-args", *extra, "-p",
                           'support_defects:=["0:voided", "0.3:voided"]'], env=env,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1 and "parameter support_defects: support defect at 0.3 m: " \
        "not at a sleeper" in proc.stderr, proc.stderr  # fmt: skip
    assert list(tmp_path.iterdir()) == []


def test_any_speed_and_two_wheels(cache) -> None:  # noqa: ANN001
    """Defects through the varying-speed rows and with two wheels, the same one stepper."""
    from wheelrail_ros.model import speed_profile, speed_simulation

    settings = gm.GreenMatrixSettings(speed=24.0, dt=2e-4, memory=0.02, fmax_hz=2000.0, nodes=8)
    green = _green(cache, 24.0, 2e-4, 0.02, 2000.0)
    dfs = [defects.Defect.voided(0.0)]
    n = 500
    _, const, _ = _run(green, dfs, n, -1.2, cache=cache)
    inner = speed_simulation.speed_rows(TRACK, settings, (0.0,), (20.0, 24.0), cache_dir=cache,
                                        precision="double")  # fmt: skip
    rows = defect_rows.DefectRows(inner, TRACK, dfs, (2e-4, 2000.0, 2.0, 101, 8), cache_dir=cache)
    s = VehicleStepper(rows, MODEL.wheel, MODEL.contact, start=-1.2, initial="preloaded",
                       speed=24.0, laws=rows.laws)  # fmt: skip
    lead = -1.2 + 24.0 * 2e-4 * (1 + np.arange(n))
    out = s.advance(position=lead)
    # constant speed through the varying-speed rows: the constant-speed run
    assert np.abs(out["force"][:, 0] - const["force"][:, 0]).max() < 1e-9 * P0
    # braking over the void at 10 m/s^2
    profile = speed_profile.SpeedProfile.constant_acceleration(24.0, -10.0, 0.12)
    run = speed_simulation.simulate_speed(rows, MODEL.wheel, MODEL.contact, profile, 0.12,
                                          start=-1.2)  # fmt: skip
    z = run.defects["sleeper_displacement"][:, 0]
    static = P0 * defects.sleeper_receptance(TRACK, [0.0], 0.0, 0, dfs)[0].real
    assert 0.9 * static < z.max() < 1.1 * static
    assert run.wheels[0].track_sha256 == defects.defects_hash(TRACK, dfs)
    # two wheels 2.5 m apart: both go down over the void
    vehicle, _ = vg.cached_vehicle_green(TRACK, settings, (0.0, 2.5), cache_dir=cache)
    rows2 = defect_rows.DefectRows.for_green(vehicle, TRACK, dfs, cache_dir=cache)
    s2 = VehicleStepper(rows2, MODEL.wheel, MODEL.contact, start=1.2, initial="preloaded",
                        laws=rows2.laws)  # fmt: skip
    out2 = s2.advance(700)  # the leading wheel from 1.2 m to 4.56 m, the other over the void
    regular = P0 * defects.receptance(TRACK, [0.0], 0.0, 0.0)[0].real
    w_lead, w_trail = out2["rail_displacement"][:, 0], out2["rail_displacement"][:, 1]
    assert w_trail.max() > 1.5 * regular and w_lead.max() < 1.2 * regular


def test_gap_ballast_pushes_and_never_pulls(cache) -> None:  # noqa: ANN001
    """The gap's ballast force ``[k_g (z - G) + c_g z']_+``: a fast lift-off leaves it."""
    from wheelrail_ros.model.coupled_contact import SourceLaw, _piecewise, _solve_law

    k, c, gap, dt = 7e7, 8e4, 1e-3, 1e-4
    params = SourceLaw(stiffness=-k, damping=-c, gap=gap, gap_stiffness=k,
                       gap_damping=c).params()  # fmt: skip
    # z = 1.1 mm > G, but rising 1 m/s (BDF2 from 1.2 and 1.3 mm): closed, it would pull 73 kN
    rising = (1.2e-3, 1.3e-3)
    force, slope = _piecewise(1.1e-3, *rising, params, dt)
    assert force == pytest.approx(-k * 1.1e-3 - c * (3.3e-3 - 4.8e-3 + 1.3e-3) / (2 * dt),
                                  rel=1e-12)  # fmt: skip
    assert slope == pytest.approx(-k - 1.5 * c / dt, rel=1e-12)
    # the scalar solve takes the open side there, and the closed one when it pushes
    for prev, side in ((rising, 3), ((1.0e-3, 0.9e-3), 2)):
        free = 1.1e-3 + 1e-12 * _piecewise(1.1e-3, *prev, params, dt)[0]
        p, where = _solve_law(free, 1e-12, params, *prev, dt)
        assert where == side
        assert p == pytest.approx(_piecewise(free - 1e-12 * p, *prev, params, dt)[0], rel=1e-9)
    # in a run: the ballast under a 0.2 mm gap never pulls (force from the law's own rate)
    green = _green(cache, 24.0, 2e-4, 0.02, 2000.0)
    _, out, rows = _run(green, [defects.Defect(0.0, gap=2e-4)], 500, -1.2, cache=cache)
    r = rows.receivers(out)
    z, force = r["sleeper_displacement"][:, 0], r["correction_force"][:, 0]
    b = TRACK.ballast
    rate = (3 * z[2:] - 4 * z[1:-1] + z[:-2]) / (2 * 2e-4)  # the law's BDF2 rate
    ballast = b.stiffness_z * z[2:] + b.damping_z * rate - force[2:]
    assert (z > 2e-4).sum() > 50 and ballast.min() > -1e-6 * P0
