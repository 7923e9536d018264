"""The time stepping of section 4 (eqs. 35-40) from first principles.

Most tests use a CHEAP matrix (24 m/s, dt 0.1 ms: N_g = 250 rows; memory 50 ms:
N_t = 501 lags; band limit 2000 Hz, df 4 Hz, 10 nodes), ~1 s to compute once per
module. Its steady-state RMS dynamic force on a smooth rail is 759.7 N against
757.9 N with the default matrix (dt 25 us, T 0.1 s, 2872 Hz). Numbers quoted in
comments were measured with these functions.
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters
from wheelrail_ros.model import stepper as st
from wheelrail_ros.model.track import PeriodicTrack

CHEAP_KW = dict(speed=24, dt=1e-4, memory=0.05, fmax_hz=2000, df_hz=4, nodes=10)
CHEAP = gm.GreenMatrixSettings(**CHEAP_KW)
D = 0.6
P0 = 100e3
N_BAY = 250  # steps per bay of the cheap matrix
MID = 0.3 + 3 * D  # mid span of the 4th bay: reached at 0.0875 s at 24 m/s


@pytest.fixture(scope="module")
def model():
    return parameters.preset("uic60")


@pytest.fixture(scope="module")
def cheap(model):
    return gm.compute_green_matrix(model.track, CHEAP)


def make(cheap, model, **kw):
    return st.Stepper(cheap, model.wheel, model.contact, **kw)


def flat(depth, length=0.06, centre=MID):
    return ex.Indentation(depth=depth, length=length, centre=centre)


def test_cheap_matrix_shape(cheap):
    # No timing here (benchmarks measure, in bench/): 0.9 s on an idle 2-core machine.
    assert cheap.rail.shape == (N_BAY, 501)


# ------------------------------------------------------------------ (a) statics


def test_static_deflection_after_transient(cheap, model):
    # Rest start (the paper's), smooth rail, 0.3 s: the last bay is steady.
    s = make(cheap, model, initial="rest")
    r = s.advance(3000)
    w = r["rail_displacement"][-N_BAY:]
    p = r["force"][-N_BAY:]
    zw = r["wheel_displacement"][-N_BAY:]
    # Moving-load static receptance from the matrix: a constant P0 moving at V for
    # the memory T gives w = P0 sum_m weights[row, m] (eq. 40, the trapezoid rule in
    # the lag), averaged over the bay's rows.
    weights = st.convolution_weights(cheap.rail, CHEAP.dt)
    matrix_receptance = weights.sum(axis=1).mean()
    # Independent: the periodic track's receptance at 0 Hz, averaged over the bay.
    static = PeriodicTrack(model.track, [0.0]).rail_response(cheap.positions, cheap.positions)
    static_receptance = static[0, :, 1].real.mean()
    # Measured: mean w / (P0 r_matrix) - 1 = 8.4e-5 (the correlation of the 0.76 %
    # force ripple with the row); / (P0 r_static) - 1 = 1.67e-3; r_matrix / r_static
    # - 1 = 1.58e-3: the memory T = 50 ms drops the slow tail of the Green function
    # and the load moves at 24 m/s (not quasi-statically); both are in the matrix
    # sum and neither in the 0 Hz receptance.
    assert abs(w.mean() / (P0 * matrix_receptance) - 1) < 5e-4
    assert abs(w.mean() / (P0 * static_receptance) - 1) < 5e-3
    assert abs(matrix_receptance / static_receptance - 1) < 5e-3
    # Wheel minus rail is the Hertz deflection: at every step for P (round-off) and
    # on average for P0 (second order in the ripple; measured -5.1e-6).
    hertz = (p / model.contact.hertz_constant) ** (2.0 / 3.0)
    np.testing.assert_allclose(zw - w, hertz, rtol=1e-12)
    static_hertz = (P0 / model.contact.hertz_constant) ** (2.0 / 3.0)
    assert abs((zw - w).mean() / static_hertz - 1) < 1e-4
    assert s.hertz_deflection(P0) == pytest.approx(static_hertz, rel=1e-15)
    # The mean contact force is the static load (the wheel does not drift).
    assert p.mean() == pytest.approx(P0, rel=1e-5)


def test_preloaded_start_is_the_static_state(cheap, model):
    s = make(cheap, model, initial="preloaded")
    weights = st.convolution_weights(cheap.rail, CHEAP.dt)
    assert s.force == P0
    assert s.rail_displacement == pytest.approx(P0 * weights[0].sum(), rel=1e-14)
    assert s.wheel_displacement - s.rail_displacement == pytest.approx(
        s.hertz_deflection(P0), rel=1e-10
    )
    # On a uniform track (every row the same, no parametric excitation) the
    # preloaded state is an equilibrium: P stays P0 to round-off.
    uniform = dataclasses.replace(
        cheap,
        rail=np.repeat(cheap.rail[:1], N_BAY, axis=0),
        sleeper=np.repeat(cheap.sleeper[:1], N_BAY, axis=0),
    )
    r = st.Stepper(uniform, model.wheel, model.contact, initial="preloaded").advance(500)
    assert np.abs(r["force"] / P0 - 1).max() < 1e-11


# ------------------------------------------------------------------ (b) dt convergence


def test_convergence_in_dt(model):
    # Steady-state RMS of P - mean on a smooth rail, preloaded, last 4 bays of 0.3 s,
    # for dt = 50, 25, 12.5 us. The memory is cut to T = 20 ms (N_t = 401..1601) to
    # keep the matrices cheap (the RMS is then 737.5 N instead of 759 N, but the
    # question is the time step, at fixed band limit 2000 Hz). Measured (0.6 s runs):
    # 737.947, 737.624, 737.544 N: differences -0.323, -0.081 (ratio 4.0, second order).
    rms = []
    for dt in (50e-6, 25e-6, 12.5e-6):
        settings = gm.GreenMatrixSettings(
            speed=24, dt=dt, memory=0.02, fmax_hz=2000, df_hz=4, nodes=10
        )
        matrix = gm.compute_green_matrix(model.track, settings)
        n_bay = round(D / (24 * dt))
        r = st.Stepper(matrix, model.wheel, model.contact, initial="preloaded").advance(
            round(0.3 / dt)
        )
        p = r["force"][-4 * n_bay :]
        rms.append(float(np.sqrt(np.mean((p - p.mean()) ** 2))))
    d1, d2 = rms[1] - rms[0], rms[2] - rms[1]
    assert abs(d2) < abs(d1) / 2.5, rms  # second order: ratio ~4
    assert abs(d1) < 1e-3 * rms[0], rms


# ------------------------------------------------------------------ (c) couplings


def test_wheel_and_displacement_couplings_agree(cheap, model):
    for depth in (0.35e-3, 1.5e-3):  # without and with loss of contact
        bump = flat(depth, length=0.06 if depth < 1e-3 else 0.12)
        wheel = make(cheap, model, initial="preloaded", coupling="wheel")
        a = wheel.advance(1500, excitation=bump)
        disp = make(cheap, model, initial="preloaded", coupling="displacement")
        b = disp.advance(excitation=bump, wheel_displacement=a["wheel_displacement"])
        assert np.abs(a["force"] - b["force"]).max() <= 1e-9 * P0
        np.testing.assert_allclose(b["rail_displacement"], a["rail_displacement"], rtol=1e-9)
        np.testing.assert_array_equal(a["force"] == 0.0, b["force"] == 0.0)


def test_displacement_coupling_needs_the_wheel(cheap, model):
    s = make(cheap, model, coupling="displacement")
    with pytest.raises(ValueError, match="needs wheel_displacement"):
        s.step(0.0)
    with pytest.raises(ValueError, match="needs wheel_displacement"):
        s.advance(10)


# ------------------------------------------------------------------ (d, e) flats


def test_deeper_flat_never_gives_a_smaller_impact(cheap, model):
    # Measured peaks for 0.1 .. 0.5 mm x 60 mm at mid span, cheap matrix:
    # 128.26, 155.78, 183.25, 210.64, 238.33 kN (nearly linear in the depth).
    peaks = []
    for depth in np.arange(0.1, 0.51, 0.1) * 1e-3:
        r = make(cheap, model, initial="preloaded").advance(1500, excitation=flat(depth))
        peaks.append(r["force"].max())
    assert np.all(np.diff(peaks) > 0.0), peaks
    assert peaks[0] > 101.5e3


def test_loss_of_contact_gives_exactly_zero(cheap, model):
    # The paper's Fig. 30 flat: 1.5 mm x 120 mm; the wheel loses contact twice.
    r = make(cheap, model, initial="preloaded").advance(1500, excitation=flat(1.5e-3, 0.12))
    p = r["force"]
    lost = p == 0.0
    assert lost.any()
    assert np.all(p[~lost] > 0.0)
    assert np.all(p >= 0.0)  # no tension
    runs = np.flatnonzero(np.diff(lost.astype(int)) == 1)
    assert runs.size == 2  # two separate losses of contact
    # Without contact the wheel is above the rail surface: z_w - w - z_r < 0.
    gap = r["wheel_displacement"] - r["rail_displacement"] - r["roughness"]
    assert np.all(gap[lost] < 0.0)
    assert np.all(gap[~lost] > 0.0)


def test_negative_step_loses_contact(cheap, model):
    # A 1 mm dip suddenly in the rail surface (z_r > 0) unloads the contact at once.
    s = make(cheap, model, initial="preloaded")
    r = s.advance(roughness=np.r_[np.zeros(10), np.full(200, 1e-3)])
    p = r["force"]
    assert np.all(p[:10] > 0.0)
    lost = np.flatnonzero(p == 0.0)
    # Measured: steps 10..29 without contact (2 ms: the wheel falls 1 mm minus the
    # rail's and the contact's rebound), then an impact of 194.8 kN.
    assert lost[0] == 10
    assert np.array_equal(lost, np.arange(10, lost[-1] + 1))  # one interval
    assert 15 <= lost.size <= 40
    assert s.in_contact and p.max() > 150e3


# ------------------------------------------------------------------ (f, g) state


def test_save_restore_is_bitwise(cheap, model):
    s = make(cheap, model, initial="rest", sleeper=True)
    bump = flat(0.35e-3)
    s.advance(700, excitation=bump)
    saved = s.save_state()
    first = s.advance(100, excitation=bump)
    s.restore_state(saved)
    assert s.n_steps == 700
    again = s.advance(100, excitation=bump)
    for key in first:
        np.testing.assert_array_equal(first[key], again[key], err_msg=key)


def test_step_and_advance_are_identical(cheap, model):
    bump = flat(0.35e-3, centre=0.3 + 0.6)
    a = make(cheap, model, initial="preloaded", sleeper=True)
    out = a.advance(500, excitation=bump)
    b = make(cheap, model, initial="preloaded", sleeper=True)
    rows = [b.step(float(z)) for z in out["roughness"]]
    np.testing.assert_array_equal([r.force for r in rows], out["force"])
    np.testing.assert_array_equal([r.wheel_displacement for r in rows], out["wheel_displacement"])
    np.testing.assert_array_equal([r.rail_displacement for r in rows], out["rail_displacement"])
    np.testing.assert_array_equal(
        [r.sleeper_displacement for r in rows], out["sleeper_displacement"]
    )
    np.testing.assert_array_equal([r.time for r in rows], out["time"])
    np.testing.assert_allclose([r.position for r in rows], out["position"], rtol=0, atol=1e-12)


# ------------------------------------------------------------------ (h) bad inputs


def _same_state(a, b):
    return (
        np.array_equal(a.buffer, b.buffer)
        and np.array_equal(a.istate, b.istate)
        and np.array_equal(a.fstate, b.fstate, equal_nan=True)
    )


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda s: s.step(math.nan), "roughness is not finite"),
        (lambda s: s.step(math.inf), "roughness is not finite"),
        (lambda s: s.advance(roughness=[0.0, math.nan, 0.0]), "roughness is not finite at step 1"),
        (lambda s: s.step(0.0, static_load=-1.0), "static_load must be >= 0"),
        (lambda s: s.advance(static_load=[1e5, -1.0]), "static_load must be >= 0"),
        (lambda s: s.step(0.0, static_load=math.nan), "static_load is not finite"),
        (lambda s: s.step(0.0, wheel_displacement=1e-3), "only in coupling 'displacement'"),
        (lambda s: s.advance(3, wheel_displacement=[0, 0, 0]), "only in coupling"),
        (lambda s: s.advance(3, roughness=[0.0, 0.0]), "has 2 values for 3 steps"),
        (lambda s: s.advance(-1), "whole number >= 0"),
        (lambda s: s.advance(), "give n_steps"),
    ],
)
def test_bad_inputs_leave_the_state_unchanged(cheap, model, call, message):
    s = make(cheap, model, initial="preloaded")
    s.advance(37)
    before = s.save_state()
    with pytest.raises(ValueError, match=message):
        call(s)
    assert _same_state(before, s.save_state())


def test_bad_constructor_arguments(cheap, model):
    with pytest.raises(ValueError, match=r"multiple of the step V dt = 0\.0024 m"):
        make(cheap, model, start=0.001)
    with pytest.raises(ValueError, match="nearest: 0.0024"):
        make(cheap, model, start=0.0025)
    with pytest.raises(ValueError, match="coupling must be one of wheel, displacement"):
        make(cheap, model, coupling="vehicle")
    with pytest.raises(ValueError, match="contact_law must be one of"):
        make(cheap, model, contact_law="hertzian")
    with pytest.raises(ValueError, match="initial must be one of"):
        make(cheap, model, initial="moving")
    with pytest.raises(ValueError, match="start must be a finite"):
        make(cheap, model, start=math.nan)
    # A start that is a multiple of V dt is fine, also beyond one bay.
    assert make(cheap, model, start=0.6 + 0.0024 * 7).position == pytest.approx(0.6168)


# ------------------------------------------------------------------ (i) linear law


def test_linear_stiffness_default_is_the_hertz_tangent(cheap, model):
    s = make(cheap, model, contact_law="linear")
    ch = model.contact.hertz_constant
    tangent = 1.5 * ch ** (2 / 3) * P0 ** (1 / 3)
    assert s.linear_stiffness == pytest.approx(tangent, rel=1e-14)
    assert s.linear_stiffness == pytest.approx(1.68e9, rel=2e-3)  # docs/model.md, correction 4
    # Numerically: the slope of the Hertz law at P0.
    delta = (P0 / ch) ** (2 / 3)
    h = 1e-9 * delta
    slope = ch * ((delta + h) ** 1.5 - (delta - h) ** 1.5) / (2 * h)
    assert s.linear_stiffness == pytest.approx(slope, rel=1e-6)
    paper = dataclasses.replace(model.contact, linear_stiffness=1.028e9)
    assert st.Stepper(cheap, model.wheel, paper, contact_law="linear").linear_stiffness == 1.028e9


def test_linear_law_is_hertz_to_first_order(cheap, model):
    # On a uniform track (row 0 everywhere: no parametric excitation) a sine of
    # amplitude A gives a dynamic force ~A; the two laws differ by O(A^2).
    uniform = dataclasses.replace(
        cheap,
        rail=np.repeat(cheap.rail[:1], N_BAY, axis=0),
        sleeper=np.repeat(cheap.sleeper[:1], N_BAY, axis=0),
    )
    err, dyn = [], []
    for amplitude in (0.5e-6, 1e-6):
        bump = ex.Sine(wavelength=0.1, amplitude=amplitude)
        runs = {
            law: st.Stepper(
                uniform, model.wheel, model.contact, contact_law=law, initial="preloaded"
            ).advance(1500, excitation=bump)["force"]
            for law in ("hertz", "linear")
        }
        dyn.append(np.abs(runs["hertz"] - P0).max())
        err.append(np.abs(runs["hertz"] - runs["linear"]).max())
    # Dynamic force linear in A, the difference quadratic (ratios 2 and 4).
    assert dyn[1] / dyn[0] == pytest.approx(2.0, rel=0.02)
    assert err[1] / err[0] == pytest.approx(4.0, rel=0.1)
    assert err[1] < 0.01 * dyn[1]
    # And on the real track, smooth rail: the ripple is the same to < 1 %.
    ripple = {
        law: make(cheap, model, contact_law=law, initial="preloaded").advance(1500)["force"]
        for law in ("hertz", "linear")
    }
    dev = np.abs(ripple["hertz"] - ripple["linear"]).max()
    assert dev < 0.01 * np.abs(ripple["hertz"] - P0).max()


def test_linear_law_has_no_tension(cheap, model):
    s = make(cheap, model, contact_law="linear", initial="preloaded")
    r = s.advance(roughness=np.r_[np.zeros(5), np.full(50, 1e-3)])
    assert r["force"][5] == 0.0
    assert np.all(r["force"] >= 0.0)


# ------------------------------------------------------------------ (j) Newton


def test_newton_iterations_and_hertz_residual(cheap, model):
    ch = model.contact.hertz_constant
    worst = {}
    for depth in (0.0, 0.35e-3, 1.5e-3):
        bump = flat(depth, length=0.12) if depth else ex.Smooth()
        r = make(cheap, model, initial="rest").advance(1500, excitation=bump)
        p = r["force"]
        delta = r["wheel_displacement"] - r["rail_displacement"] - r["roughness"]
        on = p > 1e3  # below 1 kN, z_w - w - z_r cancels (delta << z_w) and the
        # residual of the recomputed delta measures the subtraction, not the solve
        residual = np.abs(p[on] - ch * delta[on] ** 1.5) / p[on]
        worst[depth] = (int(r["iterations"].max()), float(residual.max()))
        assert r["iterations"].max() <= 8, worst
        assert residual.max() < 1e-12, worst
        # Zero iterations exactly when the free approach is not positive (no contact).
        assert np.all((r["iterations"] == 0) <= (p == 0.0))
    # Measured: max 5 iterations (1487 of 1500 steps take 5, 13 take 4; 0 without
    # contact), relative residuals <= 5.0e-15 (absolute <= 5.8e-10 N over all P > 0).


def test_solve_contact_root_is_exact():
    # The scalar equation P = C_H (free - c P)^1.5 directly, over decades of c.
    params = np.zeros(8)
    params[1] = 11.86e10
    for compliance in (0.0, 1e-12, 1e-10, 1e-9, 1e-8, 1e-6):
        for free in (1e-9, 1e-6, 1e-4, 1e-3):
            p, it = st._solve_contact(free, compliance, params)
            delta = free - compliance * p
            assert p == pytest.approx(params[1] * delta**1.5, rel=1e-12)
            assert it <= st.MAX_ITERATIONS
    assert st._solve_contact(0.0, 1e-9, params) == (0.0, 0)
    assert st._solve_contact(-1e-6, 1e-9, params) == (0.0, 0)


# ------------------------------------------------------------------ (k) weight representations


def test_shaped16_representation(cheap):
    from wheelrail_ros.model import _history as hist

    w = st.convolution_weights(cheap.rail, CHEAP.dt)
    rows = hist.weight_rows(w, "shaped16", CHEAP.dt)
    head = hist.shaped16_head(CHEAP.dt, w.shape[1])
    # Straight from the Green matrix (no temporaries), read-only (memory-mapped) or not:
    # the same rows bit for bit.
    read_only = np.array(cheap.rail)
    read_only.flags.writeable = False
    for g in (cheap.rail, read_only):
        fused = hist.shaped16_from_green(g, CHEAP.dt)
        for name in ("head", "body", "scale", "last", "split"):
            assert np.array_equal(getattr(fused, name), getattr(rows, name)), name
        assert np.array_equal(hist.exact_from_green(g, CHEAP.dt).head, w)
    assert head == 32 and rows.body.dtype == np.int16
    wh = rows.weights()
    assert np.array_equal(wh[:, :head], w[:, :head])  # the head is exact
    assert np.abs(rows.body).max() <= 32767 and np.all(np.log2(rows.scale) % 1 == 0)
    # Per weight, the rounding is at most a few units of the row's scale...
    err = wh - w
    assert np.all(np.abs(err[:, head:-2]) <= 2.0 * rows.scale[:, None])
    # ...but the error feedback cancels it against any force history that is constant or
    # linear in time: the static deflection (row sums) and a ramp are exact to round-off.
    ramp = np.arange(w.shape[1], dtype=float)
    for history in (np.ones(w.shape[1]), 1.0 + 1e-3 * ramp):
        exact = w @ history
        assert np.abs(wh @ history - exact).max() <= 1e-13 * np.abs(exact).max()
    # What the representation sums is what it stands for, over any lag range.
    window = 1e5 + 1e3 * np.random.default_rng(1).standard_normal(2 * w.shape[1])
    for rep, split in (("shaped16", 1), ("exact", 1), ("mixed", 20)):
        r = hist.weight_rows(w, rep, CHEAP.dt, split)
        dense = r.weights()
        for row in (0, 7, 249):
            for lo, hi in ((0, w.shape[1]), (1, 30), (20, 40), (100, 499), (495, 501)):
                got = hist.history_range(*r.arrays, row, lo, hi, window)
                m = np.arange(max(lo, 1), hi)
                want = np.dot(dense[row, m], window[m - 1])
                assert got == pytest.approx(want, rel=1e-13, abs=1e-25)
        # The exact representation's sum is the old one (stepper._history).
        full = hist.history_range(*r.arrays, 3, 0, w.shape[1], window)
        if rep == "exact":
            assert full == pytest.approx(st._history(w[3], window), rel=1e-14)


def test_shaped16_force_close_to_exact(cheap, model):
    # A 1.5 mm x 120 mm flat: an impact with loss of contact, the hardest case for a
    # representation whose error follows the force's second difference.
    bump = flat(1.5e-3, length=0.12)
    for initial in ("rest", "preloaded"):
        runs = {
            rep: make(cheap, model, initial=initial, weights=rep, sleeper=True).advance(
                1500, excitation=bump
            )
            for rep in ("exact", "shaped16")
        }
        exact, shaped = runs["exact"], runs["shaped16"]
        assert exact["force"].max() > 3e5 and exact["force"].min() == 0.0
        err = np.abs(shaped["force"] - exact["force"]).max() / exact["force"].max()
        # The error follows the force's second difference per step, so it grows with dt:
        # 4.6e-6 (rest) and 4.9e-6 (preloaded) of the peak at this matrix's dt = 0.1 ms,
        # 2.1e-7 at the default 25 us (bench/run_all.py measures that one).
        assert err < 1e-5, (initial, err)
        s_err = np.abs(shaped["sleeper_displacement"] - exact["sleeper_displacement"]).max()
        assert s_err < 1e-5 * np.abs(exact["sleeper_displacement"]).max()


def test_weights_option_refused_by_name(cheap, model):
    with pytest.raises(ValueError, match="weights must be one of"):
        make(cheap, model, weights="int8")
    with pytest.raises(ValueError, match="tail_float32_after"):
        make(cheap, model, weights="mixed")
    assert make(cheap, model, tail_float32_after=0.01).weights == "mixed"


def test_kernel_compiled_ahead_equals_jit_and_needs_no_numba(cheap, model, tmp_path):
    import subprocess
    import sys

    from wheelrail_ros.model import _aot
    from wheelrail_ros.model._stepper_kernel import _advance

    path, _ = _aot.build(tmp_path)
    module = _aot.load(tmp_path)
    assert module is not None and path.is_file()
    n = 900

    def both(s):  # noqa: ANN001, ANN202 - the JIT and the compiled-ahead step loops
        zr = flat(1.5e-3, length=0.12)(s.positions(n))
        outs = []
        for run in (_advance, lambda rail, sleeper, *rest: module.advance(*rail, *sleeper, *rest)):
            s.reset()
            out = np.empty((n, 5))
            run(s.rail_rows.arrays, s.sleeper_rows.arrays, *s._decimation, s._buf, s._istate,
                s._fstate, s._params, s.dt, zr, np.full(n, P0), np.zeros(n), out)  # fmt: skip
            outs.append(out)
        return outs

    outs = both(make(cheap, model, initial="preloaded", weights="shaped16", sleeper=True))
    assert outs[0][:, 0].min() == 0.0  # the flat lifts the wheel off
    assert np.array_equal(outs[0], outs[1], equal_nan=True)  # the same source, bit for bit
    # "decimated" rows (a band the step oversamples): the fit and the steps, bit for bit.
    band = gm.compute_green_matrix(model.track, dataclasses.replace(CHEAP, fmax_hz=1000.0))
    from wheelrail_ros.model import _history

    jit = _history.decimated_rows(band.rail, CHEAP.dt, 1000.0, from_green=True)
    head, coef, last = np.empty_like(jit.head), np.empty_like(jit.tail), np.empty_like(jit.last)
    module.decimate_green(np.array(band.rail), CHEAP.dt, True, jit.kernel, jit.decimation,
                          jit.first, 1e-9, head, coef, last)  # fmt: skip
    assert np.array_equal(head, jit.head) and np.array_equal(coef, jit.tail)
    assert np.array_equal(last, jit.last)
    s = make(band, model, initial="preloaded", sleeper=True)
    assert s.weights == "decimated"
    runs = both(s)
    assert runs[0][:, 0].min() == 0.0
    assert np.array_equal(runs[0], runs[1], equal_nan=True)
    w = st.convolution_weights(cheap.rail, CHEAP.dt)
    ahead = _history.shaped16_rows(w, 32)
    body, last = np.zeros_like(ahead.body), np.zeros_like(ahead.last)
    module.shape_rows(w, 32, ahead.scale, body, last)
    assert np.array_equal(body, ahead.body) and np.array_equal(last, ahead.last)
    scale, first, body = np.empty_like(ahead.scale), np.empty_like(ahead.head), body * 0
    module.shape_green(np.array(cheap.rail), CHEAP.dt, 32, scale, first, body, last)
    assert np.array_equal(body, ahead.body) and np.array_equal(scale, ahead.scale)
    exact = np.empty_like(w)
    module.conv_weights(np.array(cheap.rail), CHEAP.dt, exact)
    assert np.array_equal(exact, w)
    # A run through the installed package with the module built imports no numba.
    matrix = tmp_path / "cheap.npz"
    cheap.save(matrix)
    code = (
        "import sys\n"
        "from wheelrail_ros.model import green_matrix as gm, parameters, stepper\n"
        "m = parameters.preset('uic60')\n"
        f"s = gm.GreenMatrixSettings(**{CHEAP_KW!r})\n"
        f"g = gm.load_green_matrix({str(matrix)!r}, m.track, s)\n"
        "r = stepper.Stepper(g, m.wheel, m.contact, weights='shaped16').advance(200)\n"
        "from wheelrail_ros import cli\n"
        "cli.build_parser()\n"  # every command's start-up: imports no numba and no scipy
        "print('numba' in sys.modules or 'scipy' in sys.modules, r['force'][-1])\n"
    )
    env = {**os.environ, "WHEELRAIL_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120, check=True)  # fmt: skip
    numba_loaded, force = done.stdout.split()
    assert numba_loaded == "False"
    ref = make(cheap, model, weights="shaped16").advance(200)["force"][-1]
    assert float(force) == ref
    from wheelrail_ros.cli import _defects
    from wheelrail_ros.model import defect_sources

    assert _defects.DEFAULT_ZONE == defect_sources.DEFAULT_ZONE
