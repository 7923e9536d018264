"""The FMU's weight representations (mixed: float32 far tail; shaped16: int16 with error
feedback) against the Python stepper holding the same weight rows."""


import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from _fmu_helpers import CHEAP, skip_without_compiler  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from wheelrail_ros.fmi.build import MIXED_TAIL_AFTER_S, build_fmu  # noqa: E402
from wheelrail_ros.model import parameters  # noqa: E402
from wheelrail_ros.model.excitation import Indentation  # noqa: E402
from wheelrail_ros.model.green_matrix import compute_green_matrix  # noqa: E402
from wheelrail_ros.model.stepper import Stepper, convolution_weights, round_tail  # noqa: E402

# memory 0.05 s: half the lags lie beyond the 10 ms split
MODEL = parameters.preset("uic60")
FLAT = Indentation(depth=0.35e-3, length=0.06, centre=0.3 + 0.6)

skip_without_compiler()


@pytest.fixture(scope="module")
def green():
    return compute_green_matrix(MODEL.track, CHEAP)


def _run_fmu(path, tmp_path, n, sleeper=None):
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(path, unzipdir=tmp_path / "u"),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="mixed",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    zr = FLAT((1 + np.arange(n)) * CHEAP.speed * CHEAP.dt)
    forces = []
    for k in range(n):
        fmu.setReal([vr["irregularity"]], [zr[k]])
        fmu.doStep(k * CHEAP.dt, CHEAP.dt)
        forces.append(fmu.getReal([vr["contact_force"]])[0])
        if sleeper is not None:
            sleeper.append(fmu.getReal([vr["sleeper_displacement"]])[0])
    fmu.terminate()
    fmu.freeInstance()
    return np.array(forces), zr


def test_mixed_fmu_equals_the_python_stepper_with_the_same_weights(green, tmp_path):
    path = build_fmu(green, tmp_path / "mixed.fmu", precision="mixed", initial="rest")
    forces, zr = _run_fmu(path, tmp_path, 600)
    mixed = Stepper(green, MODEL.wheel, MODEL.contact, weights="exact",
                    tail_float32_after=MIXED_TAIL_AFTER_S)  # fmt: skip
    expected = mixed.advance(roughness=zr)["force"]
    np.testing.assert_allclose(forces, expected, rtol=1e-12, atol=1e-12 * expected.max())
    assert expected.max() > 1.2e5  # the flat's impact is in the run
    # ... and stays within a controlled distance of the exact weights (measured 1.6e-8).
    exact = Stepper(green, MODEL.wheel, MODEL.contact, weights="exact").advance(roughness=zr)
    exact = exact["force"]
    difference = np.max(np.abs(forces - exact)) / exact.max()
    assert 0.0 < difference < 1e-7


@pytest.mark.parametrize("initial", ["rest", "preloaded"])
def test_shaped16_fmu_equals_the_python_stepper(green, tmp_path, initial):
    """Stepper(weights="shaped16") (model/_history.py): the FMU ships its rows as they are."""
    path = build_fmu(green, tmp_path / "s16.fmu", precision="shaped16", initial=initial)
    sleeper = []
    forces, zr = _run_fmu(path, tmp_path, 600, sleeper)
    shaped = Stepper(green, MODEL.wheel, MODEL.contact, weights="shaped16", sleeper=True,
                     initial=initial)  # fmt: skip
    res = shaped.advance(roughness=zr)
    expected = res["force"]
    np.testing.assert_allclose(forces, expected, rtol=1e-12, atol=1e-12 * expected.max())
    s = res["sleeper_displacement"]
    np.testing.assert_allclose(sleeper, s, rtol=1e-12, atol=1e-12 * np.abs(s).max())
    assert expected.max() > 1.2e5
    exact = Stepper(green, MODEL.wheel, MODEL.contact, initial=initial).advance(roughness=zr)
    difference = np.max(np.abs(forces - exact["force"])) / exact["force"].max()
    assert 0.0 < difference < 1e-5  # the representation's own error (1.0e-6 here, dt 0.1 ms)


def test_round_tail_rounds_only_the_far_lags(green):
    w = convolution_weights(green.rail, CHEAP.dt)
    r = round_tail(w, CHEAP.dt, MIXED_TAIL_AFTER_S)
    split = round(MIXED_TAIL_AFTER_S / CHEAP.dt)
    np.testing.assert_array_equal(r[:, :split], w[:, :split])
    np.testing.assert_array_equal(r[:, split:], w[:, split:].astype(np.float32))
    assert np.any(r[:, split:] != w[:, split:])
    with pytest.raises(ValueError, match="tail_float32_after"):
        round_tail(w, CHEAP.dt, float("nan"))


def test_build_refuses_an_unknown_precision(green, tmp_path):
    with pytest.raises(ValueError, match="precision must be one of float64, mixed, shaped16, "
                                         "decimated"):  # fmt: skip
        build_fmu(green, tmp_path / "x.fmu", precision="half")


def test_build_refuses_decimated_where_it_does_not_apply(green, tmp_path):
    """fmax 2000 Hz at dt = 0.1 ms: D = floor(1 / (3.4 fmax dt)) = 1, no coarser grid."""
    with pytest.raises(ValueError, match='weights="decimated" needs a step'):
        build_fmu(green, tmp_path / "x.fmu", precision="decimated")
    assert not (tmp_path / "x.fmu").exists()


@pytest.mark.parametrize(("changes", "expected"), [
    ({"dt": 25e-6, "memory": 0.01}, "shaped16"),  # 401 lags: too few for decimated
    ({"fmax_hz": 1000.0}, "decimated"),  # D = 2
])  # fmt: skip
def test_default_fmu_holds_the_default_weights(tmp_path, changes, expected):
    """build_fmu(precision=None) holds Stepper's default rows for the matrix (default_weights)."""
    import dataclasses
    import zipfile

    from wheelrail_ros.fmi.track_resource import read_resource

    green = compute_green_matrix(MODEL.track, dataclasses.replace(CHEAP, **changes))
    path = build_fmu(green, tmp_path / "default.fmu")
    with zipfile.ZipFile(path) as zf:
        _, rows = read_resource(zf.read("resources/green.bin"))
    stepper = Stepper(green, MODEL.wheel, MODEL.contact, sleeper=True)
    assert stepper.rail_rows.representation == expected
    for stack, want in zip(rows.stacks, (stepper.rail_rows, stepper.sleeper_rows), strict=True):
        for name in ("head", "body", "scale", "tail", "last", "split", "kernel"):
            got = getattr(stack, name)
            np.testing.assert_array_equal(got, np.broadcast_to(getattr(want, name), got.shape))
        assert (stack.decimation, stack.first) == (want.decimation, want.first)
