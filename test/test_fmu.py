"""The WheelRailTrack FMU (fmu/src, wheelrail_ros.fmi.build) against the Python stepper.

The FMU is built once per module from a cheap Green matrix (250 x 501, dt = 0.1 ms).
The C port keeps the Python kernel's operation order; only the history sum is
vectorised differently (numba and gcc each reassociate it), so results agree to
round-off, checked here to 1e-12 of the force scale step by step and 1e-9 through
fmpy.simulate_fmu.
"""

from __future__ import annotations

import math
import shutil
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from _fmu_helpers import CHEAP, cheap_green, skip_without_compiler  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu  # noqa: E402

from wheelrail_ros.fmi import build as fmu_build  # noqa: E402
from wheelrail_ros.fmi.track_resource import read_resource  # noqa: E402
from wheelrail_ros.model.excitation import Indentation, Profile  # noqa: E402
from wheelrail_ros.model.parameters import Contact, Wheel  # noqa: E402
from wheelrail_ros.model.stepper import Stepper, convolution_weights  # noqa: E402

DT = CHEAP.dt
STEP = CHEAP.speed * CHEAP.dt
MASS, P0, CH = 550.0, 100e3, 11.86e10
FMI2_ERROR = 3
STEP_RTOL = 1e-12  # of the force (or displacement) scale, step by step
SIM_RTOL = 1e-9

skip_without_compiler()


# ------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def green():
    return cheap_green()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmu")


@pytest.fixture(scope="module")
def fmu_path(green, workdir):
    return fmu_build.build_fmu(green, workdir / "WheelRailTrack.fmu")


@pytest.fixture(scope="module")
def unzipped(fmu_path, workdir):
    return Path(extract(fmu_path, unzipdir=workdir / "unzipped"))


PROFILE = Profile(
    tuple(np.linspace(-1.0, 3.0, 801)),
    tuple(30e-6 * np.sin(2 * np.pi * np.linspace(-1.0, 3.0, 801) / 0.05)),
)


@pytest.fixture(scope="module")
def profile_csv(workdir):
    path = workdir / "profile.csv"
    rows = "\n".join(f"{x!r},{z!r}" for x, z in zip(PROFILE.x, PROFILE.z, strict=True))
    path.write_text("# a corrugation, 50 mm, 30 um\nx_m,z_r_m\n" + rows + "\n")
    return path


@pytest.fixture(scope="module")
def profile_unzipped(green, workdir, profile_csv):
    path = fmu_build.build_fmu(green, workdir / "profile.fmu", profile=profile_csv)
    return Path(extract(path, unzipdir=workdir / "profile"))


# ------------------------------------------------------------------ a minimal master


class Driver:
    """FMU2Slave with a logger that records messages; parameters by name."""

    def __init__(self, unzipdir, *, initialize=True, inputs=None, **params):
        self.md = read_model_description(str(unzipdir))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list[str] = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=str(unzipdir),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="test",
        )
        self.fmu.instantiate(callbacks=self._callbacks)
        self.time = 0.0
        self.fmu.setupExperiment(startTime=0.0)
        self.set(**params)
        if initialize:
            self.fmu.enterInitializationMode()
            self.set(**(inputs or {}))
            self.fmu.exitInitializationMode()

    def _log(self, env, name, status, category, message):
        self.messages.append(message.decode())

    def set(self, **values):
        for name, value in values.items():
            v = self.vars[name]
            vr = [v.valueReference]
            if v.type == "Real":
                self.fmu.setReal(vr, [value])
            elif v.type in ("Integer", "Enumeration"):
                self.fmu.setInteger(vr, [value])
            elif v.type == "Boolean":
                self.fmu.setBoolean(vr, [value])
            else:
                self.fmu.setString(vr, [value])

    def get(self, name):
        v = self.vars[name]
        vr = [v.valueReference]
        getter = {
            "Real": self.fmu.getReal,
            "Integer": self.fmu.getInteger,
            "Enumeration": self.fmu.getInteger,
            "Boolean": self.fmu.getBoolean,
            "String": self.fmu.getString,
        }[v.type]
        value = getter(vr)[0]
        return value.decode() if isinstance(value, bytes) else value

    def step(self, h, values=None, slopes=None):
        self.set(**(values or {}))
        for name, slope in (slopes or {}).items():
            self.fmu.setRealInputDerivatives([self.vars[name].valueReference], [1], [slope])
        self.fmu.doStep(self.time, h)
        self.time = self.time + h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


OUTPUTS = ("contact_force", "wheel_displacement_out", "rail_displacement",
           "sleeper_displacement", "position", "contact_loss")  # fmt: skip


def signals(t):
    """Smooth inputs of time: irregularity (m), static load (N), wheel displacement (m)."""
    zr = 40e-6 * np.sin(2 * np.pi * 80.0 * t) + 15e-6 * np.sin(2 * np.pi * 310.0 * t)
    p0 = P0 + 8e3 * np.sin(2 * np.pi * 25.0 * t)
    zw = 7.6e-4 * np.minimum(t / 0.005, 1.0) + 20e-6 * np.sin(2 * np.pi * 150.0 * t)
    return zr, p0, zw


def run_pair(unzipdir, green, *, coupling, initial, law="hertz", k_lin=0.0, start=0.0,
             n_comm=60, sub=5, interpolate=True, profile=None, extra=None):  # fmt: skip
    """Run the FMU (n_comm steps of `sub` dt, inputs linear over each step) and the Python
    stepper on the same per-step inputs; return both output series."""
    tc = np.arange(n_comm) * sub * DT
    u = np.array(signals(tc))  # (3, n_comm): values at the communication points
    du = (np.array(signals(tc + 1e-6)) - np.array(signals(tc - 1e-6))) / 2e-6
    if not interpolate:
        du[:] = 0.0
    if coupling == "wheel":
        u[2], du[2] = 0.0, 0.0
    names = ("irregularity", "static_load", "wheel_displacement")
    init_inputs = dict(zip(names, u[:, 0], strict=True))
    params = dict(coupling=int(coupling == "displacement"),
                  initial_state=int(initial == "preloaded"), contact_law=int(law == "linear"),
                  linear_stiffness=k_lin, start_position=start, **(extra or {}))  # fmt: skip
    drv = Driver(unzipdir, inputs=init_inputs, **params)
    fmu_out = {name: [drv.get(name)] for name in OUTPUTS}
    for c in range(n_comm):
        drv.step(sub * DT, dict(zip(names, u[:, c], strict=True)),
                 dict(zip(names, du[:, c], strict=True)) if interpolate else None)  # fmt: skip
        for name in OUTPUTS:
            fmu_out[name].append(drv.get(name))
    drv.close()
    # the same inputs, per sub-step, as the FMU forms them: u + du (j dt)
    tau = np.arange(1, sub + 1) * DT
    per_step = [(u[i][:, None] + du[i][:, None] * tau[None, :]).ravel() for i in range(3)]
    x = start + np.arange(1, n_comm * sub + 1) * STEP
    zr = per_step[0] + PROFILE(x) if profile else per_step[0]
    stepper = Stepper(
        green, Wheel(MASS, float(u[1, 0])), Contact(CH, k_lin or None), coupling=coupling,
        contact_law=law, start=start, initial=initial, sleeper=True,
    )  # fmt: skip
    r0 = u[0, 0] + (PROFILE(np.array([start]))[0] if profile else 0.0)
    stepper.reset(initial, roughness=r0)
    py0 = (stepper.force, stepper.wheel_displacement, stepper.rail_displacement,
           stepper.sleeper_displacement, stepper.position)  # fmt: skip
    res = stepper.advance(
        roughness=zr,
        static_load=per_step[1] if coupling == "wheel" else None,
        wheel_displacement=per_step[2] if coupling == "displacement" else None,
    )
    take = np.arange(sub - 1, n_comm * sub, sub)
    py = {
        "contact_force": np.r_[py0[0], res["force"][take]],
        "wheel_displacement_out": np.r_[py0[1], res["wheel_displacement"][take]],
        "rail_displacement": np.r_[py0[2], res["rail_displacement"][take]],
        "sleeper_displacement": np.r_[py0[3], res["sleeper_displacement"][take]],
        "position": np.r_[py0[4], res["position"][take]],
        "contact_loss": np.r_[py0[0] == 0.0,
                              (res["force"] == 0.0).reshape(n_comm, sub).any(axis=1)],
    }  # fmt: skip
    return {k: np.asarray(v, dtype=float) for k, v in fmu_out.items()}, py


def assert_close(fmu_out, py, rtol=STEP_RTOL):
    for name in OUTPUTS:
        a, b = fmu_out[name], np.asarray(py[name], dtype=float)
        if name == "contact_loss":
            np.testing.assert_array_equal(a, b, err_msg=name)
            continue
        scale = max(np.max(np.abs(b)), 1e-300)
        err = np.max(np.abs(a - b)) / scale
        assert err <= rtol, f"{name}: relative difference {err:.3g} > {rtol:g}"


# ------------------------------------------------------------------ the FMU itself


def test_validate_fmu(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_model_description(fmu_path, green):
    md = read_model_description(str(fmu_path))
    cs = md.coSimulation
    assert cs.canInterpolateInputs and cs.canGetAndSetFMUstate
    assert cs.canHandleVariableCommunicationStepSize and not cs.needsExecutionTool
    assert cs.maxOutputDerivativeOrder == 0
    v = {x.name: x for x in md.modelVariables}
    assert float(v["dt"].start) == DT and float(v["speed"].start) == 24.0
    assert int(v["n_positions"].start) == green.n_positions == 250
    assert int(v["n_lags"].start) == green.n_lags == 501
    assert v["static_load"].causality == "input" and float(v["static_load"].start) == P0
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
        raw = zf.read("resources/green.bin")
    assert {"binaries/linux64/WheelRailTrack.so", "resources/green.bin",
            "sources/model.c", "sources/fmi2Functions.c", "sources/cosimulation.c",
            "sources/config.h"} <= names  # fmt: skip
    assert raw[:4] == b"WRGM" and int.from_bytes(raw[4:8], "little") == 5
    assert int.from_bytes(raw[104:108], "little") == zlib.crc32(raw[108:], zlib.crc32(raw[:104]))
    _, rows = read_resource(raw)  # the weights of the (default) Python stepper, exactly
    stepper = Stepper(green, Wheel(MASS, P0), Contact(CH, None), sleeper=True)
    for stack, want in zip(rows.stacks, (stepper.rail_rows, stepper.sleeper_rows), strict=True):
        for name in ("head", "body", "scale", "tail", "last", "split"):
            got = getattr(stack, name)
            np.testing.assert_array_equal(got, np.broadcast_to(getattr(want, name), got.shape))
        np.testing.assert_array_equal(stack.kernel, getattr(want, "kernel", np.zeros(0)))
        assert (stack.decimation, stack.first) == (getattr(want, "decimation", 1),
                                                   getattr(want, "first", 0))  # fmt: skip
    if stepper.rail_rows.split[0] >= green.n_lags:  # exact: the convolution weights
        np.testing.assert_array_equal(rows.stacks[0].head, convolution_weights(green.rail, DT))
    assert rows.n_rows == 250 and rows.n_lags == 501 and rows.kind == 0


# ------------------------------------------------------------------ through fmpy.simulate_fmu


@pytest.fixture
def fmpy_input_derivatives(monkeypatch):
    """Work around fmpy 0.3.x: Input's derivative buffer is hard-wired to 9 values, so
    ``set_input_derivatives=True`` fails unless an FMU has exactly 9 Real inputs."""
    from fmpy import simulation

    original = simulation.Input.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        self.continuous = [
            info._replace(derivatives=(type(info.values)._type_ * len(info.vrs))())
            for info in self.continuous
        ]

    monkeypatch.setattr(simulation.Input, "__init__", init)


def test_simulate_smooth_rail_interpolated_load(fmu_path, green, fmpy_input_derivatives):
    """Smooth rail, P0(t) a ramp, inputs interpolated (derivatives), 1 ms steps."""
    t_end, h = 0.05, 1e-3
    ramp = np.array([(-1.0, P0 - 1e5), (1.0, P0 + 1e5)],
                    dtype=[("time", float), ("static_load", float)])  # fmt: skip
    res = fmpy.simulate_fmu(
        str(fmu_path), stop_time=t_end, output_interval=h, input=ramp,
        set_input_derivatives=True, output=["contact_force", "rail_displacement"],
    )  # fmt: skip
    n = round(t_end / DT)
    t = np.arange(1, n + 1) * DT
    # the default experiment: a preloaded start
    stepper = Stepper(green, Wheel(MASS, P0), Contact(CH, None), sleeper=False,
                      initial="preloaded")  # fmt: skip
    out = stepper.advance(static_load=P0 + 1e5 * t)
    every = round(h / DT)
    force = np.r_[P0, out["force"][every - 1 :: every]]
    assert res["contact_force"].shape == force.shape
    scale = np.max(np.abs(force))
    assert np.max(np.abs(res["contact_force"] - force)) <= SIM_RTOL * scale
    assert force[-1] > 50e3  # the load is on


def test_simulate_wheel_flat(fmu_path, green):
    """A 0.35 mm x 60 mm flat at mid span as the irregularity input, sampled per dt."""
    flat = Indentation(depth=0.35e-3, length=0.06, centre=0.9)
    n = round(0.06 / DT)
    # the step from t_k to t_k + dt sees the irregularity at the new contact point
    t = np.arange(n) * DT
    signal = np.array(list(zip(t, flat(np.arange(1, n + 1) * STEP), strict=True)),
                      dtype=[("time", float), ("irregularity", float)])  # fmt: skip
    res = fmpy.simulate_fmu(
        str(fmu_path), stop_time=n * DT, output_interval=DT, input=signal,
        start_values={"initial_state": 1}, output=["contact_force", "contact_loss"],
    )  # fmt: skip
    stepper = Stepper(green, Wheel(MASS, P0), Contact(CH, None), initial="preloaded")
    out = stepper.advance(n, excitation=flat)
    force = np.r_[P0, out["force"]]
    scale = np.max(force)
    assert np.max(np.abs(res["contact_force"] - force)) <= SIM_RTOL * scale
    assert scale > 150e3  # the flat's impact
    np.testing.assert_array_equal(res["contact_loss"][1:], out["force"] == 0.0)


# ------------------------------------------------------------------ step by step


@pytest.mark.parametrize("coupling", ["wheel", "displacement"])
@pytest.mark.parametrize("initial", ["rest", "preloaded"])
def test_step_by_step_hertz(unzipped, green, coupling, initial):
    fmu_out, py = run_pair(unzipped, green, coupling=coupling, initial=initial)
    assert_close(fmu_out, py)


@pytest.mark.parametrize("coupling", ["wheel", "displacement"])
@pytest.mark.parametrize("k_lin", [0.0, 1.028e9])
def test_step_by_step_linear_law(unzipped, green, coupling, k_lin):
    fmu_out, py = run_pair(unzipped, green, coupling=coupling, initial="preloaded",
                           law="linear", k_lin=k_lin)  # fmt: skip
    assert_close(fmu_out, py)


def test_step_by_step_held_inputs_mid_span(unzipped, green):
    fmu_out, py = run_pair(unzipped, green, coupling="wheel", initial="preloaded",
                           start=0.3, interpolate=False, sub=7)  # fmt: skip
    assert fmu_out["position"][0] == 0.3
    assert_close(fmu_out, py)


def test_loss_of_contact(unzipped, green):
    """A deep dip lifts the wheel off the rail: P = 0 exactly, contact_loss set."""
    flat = Indentation(depth=1.5e-3, length=0.1, centre=0.5)
    n = 300
    drv = Driver(unzipped, initial_state=1)
    force = []
    loss = []
    for k in range(n):
        drv.step(DT, {"irregularity": float(flat(np.array([(k + 1) * STEP]))[0])})
        force.append(drv.get("contact_force"))
        loss.append(drv.get("contact_loss"))
    drv.close()
    stepper = Stepper(green, Wheel(MASS, P0), Contact(CH, None), initial="preloaded")
    out = stepper.advance(n, excitation=flat)
    assert np.any(out["force"] == 0.0)
    np.testing.assert_array_equal(np.array(loss), out["force"] == 0.0)
    assert np.max(np.abs(np.array(force) - out["force"])) <= STEP_RTOL * np.max(out["force"])


def test_profile_file_in_resources(profile_unzipped, green):
    drv = Driver(profile_unzipped, initialize=False)
    assert drv.get("profile_file") == "profile.csv"
    drv.close()
    fmu_out, py = run_pair(profile_unzipped, green, coupling="wheel", initial="preloaded",
                           start=-0.6, profile=True)  # fmt: skip
    assert_close(fmu_out, py)


def test_profile_file_absolute_path(unzipped, green, profile_csv):
    fmu_out, py = run_pair(unzipped, green, coupling="displacement", initial="rest",
                           profile=True, extra={"profile_file": str(profile_csv)})  # fmt: skip
    assert_close(fmu_out, py)


def test_profile_errors(unzipped, workdir, profile_csv):
    drv = Driver(unzipped, initialize=False, profile_file=str(workdir / "missing.csv"))
    drv.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        drv.fmu.exitInitializationMode()
    assert any("missing.csv" in m for m in drv.messages)
    drv.fmu.freeInstance()
    # leaving the profile's range is refused before anything moves
    drv = Driver(unzipped, profile_file=str(profile_csv), start_position=2.88)
    drv.step(DT * 10)
    before = drv.get("contact_force")
    with pytest.raises(FMICallException):
        drv.step(DT * 100)
    assert any("profile" in m for m in drv.messages)
    assert drv.get("contact_force") == before and drv.get("position") == pytest.approx(2.904)
    drv.close()


# ------------------------------------------------------------------ FMU state


def _advance(drv, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        drv.step(3 * DT, {"irregularity": float(rng.normal(0, 20e-6))},
                 {"irregularity": float(rng.normal(0, 0.01))})  # fmt: skip
        out.append([drv.get(name) for name in OUTPUTS])
    return np.array(out, dtype=float)


def test_get_set_fmu_state(unzipped):
    drv = Driver(unzipped, initial_state=1)
    _advance(drv, 20, seed=1)
    state = drv.fmu.getFMUstate()
    t_saved = drv.time
    first = _advance(drv, 30, seed=2)
    drv.fmu.setFMUstate(state)
    drv.time = t_saved
    again = _advance(drv, 30, seed=2)
    np.testing.assert_array_equal(first, again)
    # serialized and read back: the same again
    blob = drv.fmu.serializeFMUstate(state)
    drv.fmu.freeFMUstate(state)
    restored = drv.fmu.deSerializeFMUstate(blob)
    drv.fmu.setFMUstate(restored)
    drv.time = t_saved
    np.testing.assert_array_equal(first, _advance(drv, 30, seed=2))
    drv.fmu.freeFMUstate(restored)
    with pytest.raises(FMICallException):  # another state's bytes
        drv.fmu.deSerializeFMUstate(blob[:-8])
    drv.close()


def test_reset_returns_to_start(unzipped):
    drv = Driver(unzipped, initial_state=1)
    first = _advance(drv, 10, seed=3)
    drv.fmu.reset()
    drv.time = 0.0
    drv.fmu.setupExperiment(startTime=0.0)
    drv.set(initial_state=1)
    drv.fmu.enterInitializationMode()
    drv.fmu.exitInitializationMode()
    np.testing.assert_array_equal(first, _advance(drv, 10, seed=3))
    drv.close()


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize("h", [1.5e-4, -1e-4, 0.0, math.nan, 1e-4 * (1 + 1e-6)])
def test_bad_step_size(unzipped, h):
    drv = Driver(unzipped, initial_state=1)
    drv.step(DT)
    before = [drv.get(name) for name in OUTPUTS]
    with pytest.raises(FMICallException) as info:
        drv.fmu.doStep(drv.time, h)
    assert "status 3" in str(info.value)
    assert any("multiple of dt" in m for m in drv.messages)
    assert [drv.get(name) for name in OUTPUTS] == before
    drv.step(DT)  # still usable
    drv.close()


def test_step_size_within_round_off(unzipped):
    drv = Driver(unzipped)
    drv.step(10 * DT * (1 + 1e-12))
    assert drv.get("position") == pytest.approx(10 * STEP, rel=1e-12)
    drv.close()


@pytest.mark.parametrize(("name", "value"), [("irregularity", math.nan),
                                             ("static_load", math.inf),
                                             ("wheel_displacement", -math.inf),
                                             ("static_load", -1.0)])  # fmt: skip
def test_bad_input(unzipped, green, name, value):
    drv = Driver(unzipped, initial_state=1)
    undisturbed = Driver(unzipped, initial_state=1)
    for d in (drv, undisturbed):
        d.step(5 * DT)
    drv.set(**{name: value})
    with pytest.raises(FMICallException):
        drv.fmu.doStep(drv.time, DT)
    assert any(name in m for m in drv.messages)
    drv.set(**{name: P0 if name == "static_load" else 0.0})
    for d in (drv, undisturbed):
        d.step(5 * DT)
    assert [drv.get(n) for n in OUTPUTS] == [undisturbed.get(n) for n in OUTPUTS]
    drv.close()
    undisturbed.close()


def test_nan_derivative(unzipped):
    drv = Driver(unzipped)
    with pytest.raises(FMICallException):
        drv.step(DT, slopes={"irregularity": math.nan})
    drv.close()


def test_do_step_before_initialization(unzipped):
    drv = Driver(unzipped, initialize=False)
    with pytest.raises(FMICallException):
        drv.fmu.doStep(0.0, DT)
    assert any("not initialized" in m for m in drv.messages)
    drv.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        drv.fmu.doStep(0.0, DT)
    drv.fmu.exitInitializationMode()
    drv.step(DT)
    drv.close()


def test_wrong_communication_point(unzipped):
    drv = Driver(unzipped)
    with pytest.raises(FMICallException):
        drv.fmu.doStep(1.0, DT)
    assert any("currentCommunicationPoint" in m for m in drv.messages)
    drv.close()


def test_bad_parameters(unzipped):
    drv = Driver(unzipped, initialize=False, start_position=0.001)  # not a multiple of V dt
    drv.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        drv.fmu.exitInitializationMode()
    assert any("start_position" in m for m in drv.messages)
    drv.fmu.freeInstance()
    drv = Driver(unzipped)
    with pytest.raises(FMICallException):  # a fixed parameter while stepping
        drv.set(wheel_mass=600.0)
    with pytest.raises(FMICallException):
        drv.set(coupling=2)
    with pytest.raises(FMICallException):  # a constant
        drv.set(dt=1.0)
    drv.close()


def _copy(unzipped, tmp_path):
    target = tmp_path / "copy"
    shutil.copytree(unzipped, target)
    return target


def _instantiate_fails(unzipdir):
    with pytest.raises(Exception, match="instantiate"):
        Driver(unzipdir)


def test_missing_resource(unzipped, tmp_path):
    target = _copy(unzipped, tmp_path)
    (target / "resources" / "green.bin").unlink()
    messages = []
    md = read_model_description(str(target))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(target), modelIdentifier="WheelRailTrack")
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, c, m: messages.append(m.decode()))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(callbacks=callbacks)
    assert any("green.bin" in m for m in messages), messages


@pytest.mark.parametrize("damage", ["magic", "version", "truncate", "hash"])
def test_damaged_resource(unzipped, tmp_path, damage):
    target = _copy(unzipped, tmp_path)
    path = target / "resources" / "green.bin"
    raw = bytearray(path.read_bytes())
    if damage == "magic":
        raw[:4] = b"XXXX"
    elif damage == "version":
        raw[4] = 9
    elif damage == "truncate":
        raw = raw[:-8]
    else:
        raw[40] = ord("0") if raw[40] != ord("0") else ord("1")
    path.write_bytes(bytes(raw))
    _instantiate_fails(target)


def test_wrong_guid(unzipped):
    md = read_model_description(str(unzipped))
    fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=str(unzipped),
                    modelIdentifier=md.coSimulation.modelIdentifier)  # fmt: skip
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate()


# ------------------------------------------------------------------ the build


def test_build_from_file(green, tmp_path):
    path = tmp_path / "g.npz"
    green.save(path)
    out = fmu_build.build_fmu(path, tmp_path / "x.fmu")
    assert zipfile.is_zipfile(out)


def test_build_errors(green, tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="no such file"):
        fmu_build.build_fmu(tmp_path / "missing.npz", tmp_path / "x.fmu")
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="corrupt"):
        fmu_build.build_fmu(tmp_path / "bad.npz", tmp_path / "x.fmu")
    with pytest.raises(ValueError, match="fmi_version"):
        fmu_build.build_fmu(green, tmp_path / "x.fmu", fmi_version=4)
    with pytest.raises(ValueError, match="no such directory"):
        fmu_build.build_fmu(green, tmp_path / "nodir" / "x.fmu")
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(RuntimeError, match="no C compiler"):
        fmu_build.build_fmu(green, tmp_path / "x.fmu")
    assert not (tmp_path / "x.fmu").exists()


def test_cli_fmu(green, tmp_path):
    from wheelrail_ros.cli import fmu as cli_fmu
    path = tmp_path / "g.npz"
    green.save(path)
    out = tmp_path / "cli.fmu"
    assert cli_fmu.main(["--green", str(path), "-o", str(out)]) == 0
    assert validate_fmu(str(out)) == []
    assert cli_fmu.main(["--green", str(tmp_path / "missing.npz"), "-o", str(out)]) == 2
    from wheelrail_ros import cli
    out.unlink()
    assert cli.main(["fmu", "--green", str(path), "-o", str(out), "--track", "uic60"]) == 0
    assert zipfile.is_zipfile(out)


def test_logger_keeps_percent(unzipped):
    # the logger is given a printf format: '%' from paths or values must be escaped
    drv = Driver(unzipped, initialize=False, profile_file="/nonexistent/100%.csv")
    drv.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        drv.fmu.exitInitializationMode()
    assert any("100%%.csv" in m for m in drv.messages)
    drv.fmu.freeInstance()
