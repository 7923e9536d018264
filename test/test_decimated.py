"""The ``"decimated"`` weight rows of the one-wheel stepper (model/_decimation.py).

A BAND matrix (24 m/s, dt 0.1 ms, memory 50 ms, band limit 1000 Hz) is oversampled
enough for the scheme: D = 2, a head of 32 lags, 32-tap kernel. Numbers quoted in
comments were measured with these functions.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _speed_helpers import braking_errors

from wheelrail_ros.model import _decimation as dec
from wheelrail_ros.model import _history as hist
from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import green_table as gt
from wheelrail_ros.model import parameters
from wheelrail_ros.model import speed_rows as sr
from wheelrail_ros.model import stepper as st
from wheelrail_ros.model import vehicle_green as vg
from wheelrail_ros.model import vehicle_stepper as vs

BAND = gm.GreenMatrixSettings(speed=24, dt=1e-4, memory=0.05, fmax_hz=1000, df_hz=4, nodes=10)
P0 = 100e3


@pytest.fixture(scope="module")
def model():
    return parameters.preset("uic60")


@pytest.fixture(scope="module")
def band(model):
    return gm.compute_green_matrix(model.track, BAND)


def make(green, model, **kw):
    return st.Stepper(green, model.wheel, model.contact, **kw)


def test_layout_and_kernel():
    assert dec.decimation_factor(25e-6, 2872.0) == 4  # the default matrix
    assert dec.decimation_factor(1e-4, 1000.0) == 2
    assert dec.decimation_factor(1e-4, 2000.0) == 1  # too coarse a step: no scheme
    assert dec.layout(4001, 128, 1) is None
    first, n_coef = dec.layout(4001, 128, 4)
    assert (first, n_coef) == (17, 968)
    # Every coefficient's kernel lies inside lags 1 .. n_lags - 1.
    assert first * 4 >= 1 and (first + n_coef - 1) * 4 + 64 - 1 <= 4000
    h = dec.interpolation_kernel(4)
    assert h.size == 64 and h.sum() == pytest.approx(4.0, rel=1e-14)
    # Each polyphase branch interpolates a constant: sum_k h[i + k D] = 1 for every i.
    assert np.allclose(h.reshape(-1, 4).sum(axis=0), 1.0, atol=1e-6)


def test_representation_sums_what_it_stands_for(band):
    w = st.convolution_weights(band.rail, BAND.dt)
    rows = hist.decimated_rows(w, BAND.dt, BAND.fmax_hz)
    assert rows.representation == "decimated" and rows.decimation == 2
    assert rows.n_lags == w.shape[1] and rows.tail.dtype == np.float32
    # Straight from the Green rows, read-only (memory-mapped) or not: bit for bit; and
    # the same as from the weights up to round-off (the fit sums in another order).
    read_only = np.array(band.rail)
    read_only.flags.writeable = False
    fused = [hist.decimated_rows(g, BAND.dt, BAND.fmax_hz, from_green=True)
             for g in (band.rail, read_only)]  # fmt: skip
    for name in ("head", "tail", "last", "kernel"):
        a, b, c = (getattr(r, name) for r in (*fused, rows))
        assert np.array_equal(a, b), name
        assert np.allclose(a, c, rtol=0, atol=1e-6 * np.abs(c).max()), name
    dense = rows.weights()
    n_head, n_last = rows.head.shape[1], rows.last.shape[1]
    # Exact where it is float64: the head (with the compliance of lag 0) and the last lags.
    assert np.allclose(dense[:, :n_head], w[:, :n_head], rtol=0, atol=1e-12 * np.abs(w).max())
    assert dense[0, 0] == w[0, 0]
    assert np.allclose(dense[:, -n_last:], w[:, -n_last:], rtol=0, atol=1e-12 * np.abs(w).max())
    # Between, the fit: a band-limited row is represented to a small part of its peak.
    assert np.abs(dense - w).max() < 1e-3 * np.abs(w).max()
    assert rows.row_sums() == pytest.approx(dense.sum(axis=1), rel=1e-12)
    assert rows.row_bytes(0) < 0.4 * w.shape[1] * 8
    # The sum with the filtered force Q_j = sum_i h[i] P_{j-i} is the dense sum.
    rng = np.random.default_rng(3)
    n_lags, d = w.shape[1], rows.decimation
    force = 1e5 + 1e3 * rng.standard_normal(n_lags + 200)  # force[a] = P_{n-a}
    window = force[1:n_lags]
    n_ring = rows.first + rows.tail.shape[1] - 1
    qwindow = np.array([rows.kernel @ force[k * d : k * d + rows.kernel.size]
                        for k in range(1, n_ring + 1)])  # fmt: skip
    for row in (0, 7, 249):
        got = hist.history_decimated(rows.head, rows.tail, rows.last, row, rows.first, window,
                                     qwindow)  # fmt: skip
        want = dense[row, 1:] @ window
        assert got == pytest.approx(want, rel=1e-12)
    with pytest.raises(ValueError, match="need the band"):
        hist.weight_rows(w, "decimated", BAND.dt)


def test_force_close_to_exact_over_a_flat(band, model):
    bump = ex.Indentation(depth=1.5e-3, length=0.12, centre=2.1)
    for initial in ("rest", "preloaded"):
        runs = {
            rep: make(band, model, initial=initial, weights=rep, sleeper=True).advance(
                1500, excitation=bump
            )
            for rep in ("exact", "decimated")
        }
        exact, fit = runs["exact"], runs["decimated"]
        assert exact["force"].max() > 3e5 and exact["force"].min() == 0.0
        err = np.abs(fit["force"] - exact["force"]).max() / exact["force"].max()
        assert err < 1e-5, (initial, err)
        s_err = np.abs(fit["sleeper_displacement"] - exact["sleeper_displacement"]).max()
        assert s_err < 1e-5 * np.abs(exact["sleeper_displacement"]).max()


def test_default_and_refusal(band, model):
    assert make(band, model).weights == "decimated"
    coarse = gm.compute_green_matrix(
        model.track, gm.GreenMatrixSettings(speed=24, dt=1e-4, memory=0.02, fmax_hz=2000,
                                            df_hz=8, nodes=6))  # fmt: skip
    assert make(coarse, model).weights == "exact"  # dt 0.1 ms does not oversample 2 kHz
    with pytest.raises(ValueError, match="oversamples the band"):
        make(coarse, model, weights="decimated")


def test_state_restore_and_single_steps(band, model):
    bump = ex.Indentation(depth=0.5e-3, length=0.06, centre=1.2)
    s = make(band, model, initial="preloaded", sleeper=True)
    x = s.positions(900)
    zr = bump(x)
    s.advance(roughness=zr[:333])
    saved = s.save_state()
    rest = s.advance(roughness=zr[333:])
    s.restore_state(saved)  # the filtered-force rings are rebuilt from the force history
    again = s.advance(roughness=zr[333:])
    assert np.array_equal(rest["force"], again["force"])
    s.restore_state(saved)
    one = [s.step(float(z)).force for z in zr[333:340]]
    assert one == pytest.approx(rest["force"][:7], rel=1e-13)
    # Phases of the rings: restoring at each of the D phases continues the same run.
    for cut in (334, 335):
        t = make(band, model, initial="preloaded", sleeper=True)
        t.advance(roughness=zr[:cut])
        u = make(band, model, initial="preloaded", sleeper=True)
        u.restore_state(t.save_state())
        assert np.array_equal(t.advance(roughness=zr[cut:])["force"],
                              u.advance(roughness=zr[cut:])["force"])  # fmt: skip


# ------------------------------------------------------------------ N wheels, any speed
@pytest.fixture(scope="module")
def band_table(model):
    s = BAND  # reach for two wheels 2.5 m apart at up to 30 m/s over the 50 ms memory
    return gt.compute_green_table(model.track, s.dt, s.memory, s.fmax_hz, s.df_hz, s.nodes, 4.6)


def test_one_wheel_through_the_vehicle_kernel_is_the_stepper(band, model):
    bump = ex.Indentation(depth=1.5e-3, length=0.12, centre=2.1)
    for initial in ("rest", "preloaded"):
        a = make(band, model, initial=initial).advance(1500, excitation=bump)
        v = vs.VehicleStepper(vg.single_wheel(band), model.wheel, model.contact,
                              initial=initial, weights="decimated")  # fmt: skip
        b = v.advance(1500, excitation=bump)
        assert a["force"].min() == 0.0
        for key in ("force", "wheel_displacement", "rail_displacement"):
            np.testing.assert_allclose(b[key][:, 0], a[key], rtol=1e-12,
                                       atol=1e-12 * np.abs(a[key]).max())  # fmt: skip


def test_two_wheels_close_to_exact_and_restored_bit_for_bit(band, model):
    bogie = vg.compute_vehicle_green(band, (0.0, 2.5))
    bump = ex.Indentation(depth=1.5e-3, length=0.12, centre=2.1)

    def stepper(weights):
        return vs.VehicleStepper(bogie, model.wheel, model.contact, initial="preloaded",
                                 weights=weights)  # fmt: skip

    exact = stepper("exact").advance(1500, excitation=bump)["force"]
    s = stepper("decimated")
    fit = s.advance(1500, excitation=bump)["force"]
    assert exact[:, 0].min() == 0.0 and exact[:, 1].max() > 1.3e5  # both wheels hit
    # Measured 1.7e-7 of the peak (shaped16 at this dt: 3.4e-6).
    assert np.abs(fit - exact).max() < 2e-6 * np.abs(exact).max()
    s.reset()
    s.advance(777, excitation=bump)
    saved = s.save_state()
    rest = s.advance(723, excitation=bump)["force"]
    s.restore_state(saved)
    np.testing.assert_array_equal(s.advance(723, excitation=bump)["force"], rest)
    np.testing.assert_allclose(rest, fit[777:], rtol=1e-13, atol=1e-13 * 4e5)


def test_speed_rows_at_constant_speed_are_the_stepper(band, band_table, model):
    # 25 m/s on a 240-row grid per bay: the speed rows' rows are the constant-speed ones.
    green = gm.compute_green_matrix(model.track, dataclasses.replace(BAND, speed=25.0),
                                    table=band_table)  # fmt: skip
    exc = ex.Sine(wavelength=0.06, amplitude=10e-6) + ex.Indentation(
        depth=0.35e-3, length=0.06, centre=1.5
    )
    a = make(green, model, initial="preloaded", start=0.3).advance(1200, excitation=exc)
    rows = sr.SpeedRows(band_table, (0.0,), [20.0, 25.0, 30.0], rows_per_bay=240,
                        weights="decimated")  # fmt: skip
    b = vs.VehicleStepper(rows, model.wheel, model.contact, initial="preloaded", start=0.3,
                          speed=25.0).advance(1200, excitation=exc, speed=np.full(1200, 25.0))
    assert a["force"].max() > 1.2e5
    for key in ("force", "wheel_displacement", "rail_displacement"):
        np.testing.assert_allclose(b[key][:, 0], a[key], rtol=1e-12, atol=1e-12 * 1e5)


@pytest.mark.parametrize("offsets", [(0.0,), (0.0, 2.5)])
def test_speed_rows_braking_agree_with_the_exact_route(band_table, model, offsets):
    # The hard braking case (test_variable_speed.py): the lag blocks of "decimated" rows
    # split at coefficients (kernels centred in a block), not at lags.
    dyn, err = braking_errors(model, band_table, offsets, {
        w: lambda w=w: sr.SpeedRows(band_table, offsets, sr.speed_grid(25.0, 30.0, 2.0), weights=w)
        for w in ("exact", "decimated")
    })  # fmt: skip
    assert np.all(dyn > 2e3)
    assert np.all(err["decimated"] < 2e-3), err
    assert np.all(np.abs(err["decimated"] - err["exact"]) < 2e-4), err
