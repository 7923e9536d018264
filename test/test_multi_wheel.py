"""Several wheels on one rail, coupled through the track (the N-wheel stepper).

Cheap matrices as in test_stepper.py (dt 0.1 ms, memory 50 ms, band 2000 Hz,
10 nodes); at 25 m/s a step is 2.5 mm, so 200 m is a whole number of steps.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from wheelrail_ros.model import coupled_contact as cc
from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters
from wheelrail_ros.model import stepper as st
from wheelrail_ros.model import vehicle_green as vg
from wheelrail_ros.model import vehicle_stepper as vs

CHEAP = gm.GreenMatrixSettings(speed=25, dt=1e-4, memory=0.05, fmax_hz=2000, df_hz=4, nodes=10)
ROUGH = ex.Sine(wavelength=0.06, amplitude=10e-6)


@pytest.fixture(scope="module")
def model():
    return parameters.preset("uic60")


@pytest.fixture(scope="module")
def cheap(model):
    return gm.compute_green_matrix(model.track, CHEAP)


def flat(centre, depth=0.35e-3):
    return ex.Indentation(depth=depth, length=0.06, centre=centre)


# ------------------------------------------------------------------ the coupled contact solve


@pytest.mark.parametrize("law", ["hertz", "linear"])
def test_coupled_contact_solve(model, law):
    # Strongly coupled random systems (off-diagonals up to 30 % of the diagonal),
    # some wheels pushed off the rail: the forces satisfy every law, no tension.
    rng = np.random.default_rng(7)
    c = model.contact
    k = c.tangent_stiffness(1e5)
    dref = (1e5 / c.hertz_constant) ** (2 / 3)
    lost = 0
    for _ in range(100):
        n = int(rng.integers(2, 5))
        comp = np.diag(rng.uniform(5e-11, 2e-10, n)) + rng.uniform(-3e-11, 3e-11, (n, n))
        free = rng.uniform(-5e-5, 2e-4, n)
        p, _ = cc.solve_coupled_contact(
            free, comp, [c] * n, contact_law=law, static_loads=[1e5] * n
        )
        delta = free - comp @ p
        if law == "hertz":
            want = c.hertz_constant * np.maximum(delta, 0.0) ** 1.5
        else:
            want = np.maximum(1e5 + k * (delta - dref), 0.0)
        np.testing.assert_allclose(p, want, rtol=0, atol=1e-9 * 1e5)
        assert np.all(p >= 0.0)
        lost += int(np.sum(p == 0.0))
    assert lost > 20  # the active set was exercised


def test_pair_solve_is_the_general_solve(model):
    # Two Hertz wheels take _solve_pair, the general Newton iteration written out in
    # scalars: the same forces and iterations, bit for bit, from near and far
    # predictions, with and without contact; where it would need the safeguard it
    # hands the step to the general solver.
    rng = np.random.default_rng(11)
    c = model.contact
    params = np.zeros((2, cc.N_PARAMS))
    for i in range(2):
        params[i, :8] = cc._contact_params(c, 1e5, "hertz", 1.0, "wheel")
    kinds = {"pair": 0, "handed back": 0, "lost": 0}
    for case in range(400):
        # Every eighth system is not a track's (off-diagonals up to 5x the diagonal):
        # its Newton steps fail, which exercises the hand-back.
        wild = 1e-9 if case % 8 == 7 else 2e-11
        comp = np.diag(rng.uniform(4e-11, 2e-10, 2)) + rng.uniform(-wild, wild, (2, 2))
        free = rng.uniform(-5e-5, 2e-4, 2)
        start = (
            np.zeros(2) if case % 4 == 0
            else rng.uniform(0.0, 3e5, 2) if case % 4 == 1
            else c.hertz_constant * np.maximum(free, 0.0) ** 1.5 * rng.uniform(0.9, 1.1, 2)
        )  # fmt: skip
        general, pair = start.copy(), start.copy()
        it_general, it_pair = np.zeros(2), np.full(2, -1.0)
        cc._solve_newton(free, comp, params, general, it_general, np.zeros((7, 2)),
                         np.zeros((2, 2)), 1.0)  # fmt: skip
        if cc._solve_pair(free, comp, params, pair, it_pair):
            kinds["pair"] += 1
            np.testing.assert_array_equal(pair, general)
            np.testing.assert_array_equal(it_pair, it_general)
        else:
            kinds["handed back"] += 1
            np.testing.assert_array_equal(pair, start)  # untouched
        both = start.copy()
        it_both = np.zeros(2)
        cc._solve_coupled(free, comp, params, both, it_both, np.zeros((7, 2)), np.zeros((2, 2)),
                          1.0)  # fmt: skip
        np.testing.assert_array_equal(both, general)
        kinds["lost"] += int(np.sum(general == 0.0))
    assert kinds["pair"] > 300 and kinds["handed back"] > 5 and kinds["lost"] > 40, kinds


def test_uncoupled_solve_is_the_single_wheel_solve(model):
    comp = np.diag([8e-11, 9e-11])
    p, _ = cc.solve_coupled_contact([1e-4, 2e-4], comp, [model.contact] * 2)
    for i, free in enumerate([1e-4, 2e-4]):
        one, _ = cc.solve_coupled_contact([free], comp[i : i + 1, i : i + 1], [model.contact])
        assert p[i] == one[0]


# ------------------------------------------------------------------ validation


@pytest.mark.parametrize("initial", ["rest", "preloaded"])
@pytest.mark.parametrize("coupling", ["wheel", "displacement"])
def test_one_wheel_equals_stepper(cheap, model, initial, coupling):
    exc = ROUGH + flat(1.5)
    kw = {"coupling": coupling, "initial": initial, "start": 0.3}
    a = st.Stepper(cheap, model.wheel, model.contact, **kw)
    b = vs.VehicleStepper(vg.single_wheel(cheap), model.wheel, model.contact, **kw)
    zw = 1e-4 + 2e-5 * np.sin(np.arange(1500) * 0.01) if coupling == "displacement" else None
    ra = a.advance(1500, excitation=exc, wheel_displacement=zw)
    rb = b.advance(1500, excitation=exc, wheel_displacement=None if zw is None else zw[:, None])
    assert ra["force"].max() > (1.2e5 if coupling == "wheel" else 5e4)  # the flat hits
    for key in ("force", "wheel_displacement", "rail_displacement"):
        np.testing.assert_allclose(rb[key][:, 0], ra[key], rtol=1e-12, atol=1e-12 * 1e5)
    np.testing.assert_allclose(rb["position"][:, 0], ra["position"], rtol=0, atol=1e-12)


def test_two_wheels_200_m_apart_are_independent(cheap, model):
    green = vg.compute_vehicle_green(cheap, (0.0, 200.0))
    # Every cross pair is beyond the reach: dropped, and what it drops is stated.
    assert (green.pair_index == np.array([[0, -1], [-1, 0]])).all()
    assert 0.0 < green.dropped_max_abs < 0.05 * cheap.rail.max()
    heavy = dataclasses.replace(model.wheel, static_load=120e3)
    wheel_flat = flat(-198.0)  # along the track, where wheel 1's contact point passes
    b = vs.VehicleStepper(green, [model.wheel, heavy], model.contact, initial="preloaded")
    rb = b.advance(2000, excitation=ROUGH, wheel_excitation={1: wheel_flat})
    a0 = st.Stepper(cheap, model.wheel, model.contact, initial="preloaded")
    a1 = st.Stepper(cheap, heavy, model.contact, initial="preloaded", start=-200.0)
    r0 = a0.advance(2000, excitation=ROUGH)
    r1 = a1.advance(2000, excitation=ROUGH + wheel_flat)
    assert r1["force"].max() > 1.5e5
    np.testing.assert_allclose(rb["force"][:, 0], r0["force"], rtol=1e-9, atol=1e-9 * 1e5)
    np.testing.assert_allclose(rb["force"][:, 1], r1["force"], rtol=1e-9, atol=1e-9 * 1e5)
    np.testing.assert_allclose(rb["position"][:, 1], r1["position"], atol=1e-9)


def test_step_and_advance_share_the_kernel_compile(cheap, model):
    # advance() and step(), with scalars, per-wheel arrays or defaults, pass the kernel
    # writeable arrays: a read-only one (a broadcast default) is another numba type,
    # i.e. a second compile of seconds, which a node's first tick would wait for.
    from wheelrail_ros.model import _vehicle_kernel as vk

    green = vg.compute_vehicle_green(cheap, (0.0, 2.5))
    b = vs.VehicleStepper(green, model.wheel, model.contact, initial="preloaded")
    b.advance(3)
    b.advance(2, roughness=np.zeros((2, 2)), static_load=np.full((2, 2), 1e5))
    b.step(0.0)
    b.step(np.zeros(2), static_load=1e5)
    c = vs.VehicleStepper(green, model.wheel, model.contact, coupling="displacement")
    c.advance(2, wheel_displacement=np.broadcast_to(1e-4, (2, 2)))
    c.step(wheel_displacement=[1e-4, 1e-4])
    inputs = (21, 22, 23)  # roughness, static_load, wheel_in
    for sig in vk._advance_vehicle.signatures:  # "readonly array(...)" otherwise
        assert all(str(sig[i]) == "array(float64, 2d, C)" for i in inputs), sig


def test_save_restore_and_set_parameters(cheap, model):
    green = vg.compute_vehicle_green(cheap, (0.0, 200.0))
    s = vs.VehicleStepper(green, model.wheel, model.contact, initial="preloaded")
    s.advance(300, excitation=ROUGH)
    saved = s.save_state()
    first = s.advance(200, excitation=ROUGH)
    s.restore_state(saved)
    again = s.advance(200, excitation=ROUGH)
    np.testing.assert_array_equal(first["force"], again["force"])
    s.restore_state(saved)
    heavy = dataclasses.replace(model.wheel, static_load=150e3)
    s.set_parameters(wheels=[model.wheel, heavy])
    later = s.advance(1500, excitation=ROUGH)
    mean = later["force"][-500:].mean(axis=0)
    assert abs(mean[0] - 100e3) < 2e3 and abs(mean[1] - 150e3) < 3e3


def test_bad_inputs_are_refused(cheap, model):
    with pytest.raises(parameters.ParameterError, match="must be 0"):
        vg.check_offsets([1.0, 2.5])
    with pytest.raises(parameters.ParameterError, match="same offset"):
        vg.check_offsets([0.0, 2.5, 2.5])
    s = vs.VehicleStepper(vg.single_wheel(cheap), model.wheel, model.contact)
    with pytest.raises(ValueError, match="not finite at step 3, wheel 0"):
        s.advance(5, roughness=np.array([0, 0, 0, np.nan, 0])[:, None])
    with pytest.raises(ValueError, match="wheel excitation for wheel 2"):
        s.advance(5, wheel_excitation={2: flat(1.0)})
    with pytest.raises(ValueError, match="wheels: 3 given for 1"):
        vs.VehicleStepper(vg.single_wheel(cheap), [model.wheel] * 3, model.contact)
    assert s.n_steps == 0


# ------------------------------------------------------------------ command line

CHEAP_ARGS = ("--speed", "25", "--dt", "1e-4", "--memory", "0.05", "--fmax", "2000", "--df", "4")


def _run_cli(capsys, *argv):
    from wheelrail_ros import cli

    status = cli.main(list(argv))
    out = capsys.readouterr()
    return status, out.out, out.err


def test_cli_wheels_json(cheap, model, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("WHEELRAIL_CACHE_DIR", str(tmp_path))
    cheap.save(tmp_path / "single.npz")
    flat_spec = "flat:depth=0.35e-3,length=0.06,centre=-198,circumference=3"
    status, out, _ = _run_cli(
        capsys, "simulate", *CHEAP_ARGS, "--green", str(tmp_path / "single.npz"),
        "--duration", "0.1", "--wheels", "0,200", "--wheel-excitation", f"1={flat_spec}",
        "--json", "-q",
    )  # fmt: skip
    assert status == 2  # --green with several wheels needs a vehicle file
    status, out, _ = _run_cli(
        capsys, "simulate", *CHEAP_ARGS, "--nodes", "10", "--duration", "0.2",
        "--wheels", "0,200", "--wheel-excitation", f"1={flat_spec}", "--json", "-q",
    )  # fmt: skip
    assert status == 0
    doc = json.loads(out)
    assert [w["offset_m"] for w in doc["wheels"]] == [0.0, 200.0]
    single = {"force_min_n", "force_max_n", "force_mean_n", "force_rms_dynamic_n",
              "peak_force_n", "contact_loss_s", "impacts", "window_s"}  # fmt: skip
    for w in doc["wheels"]:
        assert single | {"rail_displacement_mean_m", "wheel_displacement_mean_m"} <= set(w)
    lead, trail = doc["wheels"]
    # The flat of wheel 1 hits at -198 m and 3 m later (t = 0.08 s and 0.2 s); wheel 0
    # does not feel it (200 m away).
    assert trail["peak_force_n"] > 1.8e5 and abs(trail["peak_time_s"] - 0.08) < 2e-3
    assert lead["peak_force_n"] < 1.05e5
    assert doc["peak_wheel"] == 1 and doc["force_max_n"] == trail["force_max_n"]
    assert 6e-4 < lead["rail_displacement_mean_m"] < 1e-3
    # The same run as a single wheel: the same numbers for wheel 0.
    status, out, _ = _run_cli(
        capsys, "simulate", *CHEAP_ARGS, "--nodes", "10", "--duration", "0.2", "--json", "-q"
    )
    one = json.loads(out)
    assert one["force_rms_dynamic_n"] == pytest.approx(lead["force_rms_dynamic_n"], rel=1e-9)
    assert one["rail_displacement_mean_m"] == pytest.approx(
        lead["rail_displacement_mean_m"], rel=1e-9
    )


def test_cli_wheel_errors(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("WHEELRAIL_CACHE_DIR", str(tmp_path))
    for argv, needle in (
        (("--wheels", "1,2.5"), "must be 0"),
        (("--wheels", "0,x"), "comma-separated offsets"),
        (("--wheels", "0,2.5", "--wheel-excitation", "2=smooth"), "wheels 0..1"),
        (("--wheel-excitation", "0=smooth"), "needs --wheels"),
        (("--wheels", "0", "--wheel-excitation", "a=smooth"), "I=SPEC"),
    ):
        status, _, err = _run_cli(capsys, "simulate", "--duration", "0.1", *argv)
        assert status == 2 and needle in err and err.count("\n") == 1, err


# ------------------------------------------------------------------ cross Green functions


def _table(model, fmax=2000.0, nodes=10, dt=1e-4, memory=0.05, reach=4.0):
    from wheelrail_ros.model import green_table as gt

    return gt.compute_green_table(model.track, dt, memory, fmax, 4.0, nodes, reach)


@pytest.mark.parametrize("delta", [2.5, -2.5])
def test_static_limit_is_the_static_deflection_line(model, delta):
    # Everything slow: the weights of a cross matrix summed over the memory (a constant
    # force of 1 N held by wheel j) tend to the static deflection at wheel i, from the
    # periodic track at 0 Hz, 2.5 m away: the rail is lifted there (negative).
    from wheelrail_ros.model.track import PeriodicTrack

    x = np.linspace(0.0, 0.6, 7)[:-1]
    static = PeriodicTrack(model.track, [0.0]).rail_response(x, x - delta)[0, :, 1].real
    assert np.all(static < 0.0)
    errors = []
    for speed, memory in ((2.0, 0.2), (1.0, 0.2)):
        table = _table(model, dt=2e-4, memory=memory, reach=abs(delta) + speed * memory + 0.6)
        weights = st.convolution_weights(table.rail_matrix(x, delta, speed), 2e-4)
        errors.append(np.max(np.abs(weights.sum(axis=1) / static - 1.0)))
    # Measured: 1.1e-3 / 8.1e-4 (behind / ahead) at 2 m/s, 5.2e-4 / 3.5e-4 at 1 m/s.
    assert errors[1] < 1.5e-3 and errors[1] < 0.7 * errors[0]


def test_cross_green_functions_reciprocity_and_convergence(model):
    from wheelrail_ros.model import impulse

    x = np.array([0.0, 0.1, 0.3, 0.45])
    speed = 25.0
    ref = _table(model, nodes=12, reach=4.0)
    cross = ref.rail_matrix(x, 2.5, speed)
    # Reciprocity, by the direct route (the periodic track's receptance at the swapped
    # points, eq. (12)): the response at the source point to an impulse at the receiver.
    lags = np.arange(cross.shape[1])
    for r in (0, 2):
        xi = x[r] - 2.5 - speed * lags * 1e-4
        direct = impulse.real_green_function(
            model.track, xi, x[r], lags * 1e-4, fmax_hz=2000.0, df_hz=4.0
        )
        # Measured 8.5e-9 and 2e-9 of the peak.
        assert np.max(np.abs(np.diag(direct) - cross[r])) < 1e-7 * np.abs(cross[r]).max()
    # Convergence in the nodes per bay (measured 1.7e-3, 3.6e-5 of the peak at 6, 8).
    errs = [
        np.abs(_table(model, nodes=n, reach=4.0).rail_matrix(x, 2.5, speed) - cross).max()
        for n in (6, 8)
    ]
    assert errs[1] < 1e-4 * np.abs(cross).max() < errs[0]
    # Convergence in the band limit, of the response to a 2 ms half-sine force pulse
    # (measured 5.7 %, 1.3 % of the peak at 1000, 2000 Hz against 3500 Hz, 25 m/s).
    t = lags * 1e-4
    pulse = np.where(t < 2e-3, np.sin(np.pi * t / 2e-3), 0.0)

    def response(fmax):
        rows = _table(model, fmax=fmax, reach=4.0).rail_matrix(x, 2.5, speed)
        return np.array([np.convolve(row, pulse)[: t.size] for row in rows])

    top = response(3500.0)
    band = [np.abs(response(f) - top).max() / np.abs(top).max() for f in (1000.0, 2000.0)]
    assert band[1] < 0.04 < band[0] and band[1] < 0.5 * band[0]


# ------------------------------------------------------------------ a bogie


@pytest.fixture(scope="module")
def bogie(cheap, tmp_path_factory):
    # 2.5 m is 1041 steps of 2.4 mm and 1.6 mm: an offset off the step grid.
    cheap24 = gm.compute_green_matrix(cheap.track, dataclasses.replace(CHEAP, speed=24.0))
    cache = tmp_path_factory.mktemp("table")
    return cheap24, vg.compute_vehicle_green(cheap24, (0.0, 2.5), cache_dir=cache)


def test_bogie_matrices_and_file(bogie, tmp_path):
    single, green = bogie
    assert green.keys == ((0.0, 0.0), (0.0, 2.5), (0.0016, -2.5), (0.0016, 0.0))
    assert green.pair_index.tolist() == [[0, 1], [2, 3]] and green.dropped_max_abs == 0.0
    # Wheel 1's own matrix is the single-wheel matrix 1.6 mm further on: between rows.
    own = green.matrices[3]
    assert np.abs(own - single.rail).max() < 0.05 * np.abs(single.rail).max()
    path = tmp_path / "bogie.npz"
    green.save(path)
    back = vg.load_vehicle_green(path, single.track, single.settings, (0.0, 2.5))
    for a, b in zip(back.matrices, green.matrices, strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(gm.GreenMatrixFileError, match="stale, computed for offsets"):
        vg.load_vehicle_green(path, offsets=(0.0, 2.4))
    single.save(tmp_path / "single.npz")  # a single-wheel file is not a vehicle file
    with pytest.raises(gm.GreenMatrixFileError, match="foreign"):
        vg.load_vehicle_green(tmp_path / "single.npz")


def test_bogie_mean_deflection_and_precision(bogie, model):
    single, green = bogie
    n_bay, n = 250, 1750  # 7 bays; the last 5 after the memory
    one = vs.VehicleStepper(
        vg.single_wheel(single), model.wheel, model.contact, initial="preloaded"
    )
    w_one = one.advance(n)["rail_displacement"][-5 * n_bay :, 0].mean()
    two = vs.VehicleStepper(green, model.wheel, model.contact, initial="preloaded")
    out = two.advance(n)
    w_two = out["rail_displacement"][-5 * n_bay :].mean(axis=0)
    # The other wheel's static deflection line lifts the rail (by about 3 %): the mean
    # difference is P0 times the mean cross weights (a constant force at speed V).
    for i, q in ((0, 1), (1, 2)):
        lift = 100e3 * st.convolution_weights(green.matrices[q], CHEAP.dt).sum(axis=1).mean()
        assert -0.05 * w_one < lift < -0.01 * w_one
        assert abs((w_two[i] - w_one) / lift - 1.0) < 0.02
    mixed = vs.VehicleStepper(
        green, model.wheel, model.contact, initial="preloaded", precision="mixed"
    )
    diff = np.abs(mixed.advance(n)["force"] - out["force"]).max()
    assert 0.0 < diff < 1e-6 * 100e3
