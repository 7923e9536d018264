"""The WheelRailTrack FMU, FMI 3.0 Co-Simulation (fmu/src/fmi3Functions.c), against FMI 2, Python.

The same model (fmu/track/model.c) behind FMI 3 glue: the same variables, value
references and start values, the same results. FMI 3.0 has no input derivatives, so
the inputs are held over a communication step here (in the FMI 2 FMU too, for the
comparisons). Built once per module from the cheap matrix (250 x 501, dt = 0.1 ms).
"""

from __future__ import annotations

import ctypes
import math
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from _fmu_helpers import CHEAP, cheap_green, skip_without_compiler  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi3 import FMU3Model, FMU3Slave, fmi3Boolean, fmi3Float64  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from wheelrail_ros.fmi import build as fmu_build  # noqa: E402
from wheelrail_ros.model.excitation import Indentation  # noqa: E402
from wheelrail_ros.model.parameters import Contact, Wheel  # noqa: E402
from wheelrail_ros.model.stepper import Stepper  # noqa: E402

DT = CHEAP.dt
STEP = CHEAP.speed * CHEAP.dt
MASS, P0, CH = 550.0, 100e3, 11.86e10
FMI3_ERROR = 3
STEP_RTOL = 1e-12
SIM_RTOL = 1e-9
VR_TIME = 1000

skip_without_compiler()


# ------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def green():
    return cheap_green()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmu3")


@pytest.fixture(scope="module")
def fmu_path(green, workdir):
    return fmu_build.build_fmu(green, workdir / "WheelRailTrack3.fmu", fmi_version=3)


@pytest.fixture(scope="module")
def fmu2_path(green, workdir):
    return fmu_build.build_fmu(green, workdir / "WheelRailTrack2.fmu", fmi_version=2)


@pytest.fixture(scope="module")
def unzipped(fmu_path, workdir):
    return Path(extract(fmu_path, unzipdir=workdir / "unzipped"))


# ------------------------------------------------------------------ a minimal FMI 3 master


class Driver:
    """FMU3Slave with a logger that records messages; parameters by name."""

    def __init__(self, unzipdir, *, initialize=True, inputs=None, start_time=0.0, **params):
        self.md = read_model_description(str(unzipdir))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list[str] = []
        self.statuses: list[int] = []
        self.fmu = FMU3Slave(
            guid=self.md.guid,
            unzipDirectory=str(unzipdir),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="test",
        )
        self.fmu.instantiate(logMessage=self._log)
        self.time = start_time
        self.set(**params)
        if initialize:
            self.fmu.enterInitializationMode(startTime=start_time)
            self.set(**(inputs or {}))
            self.fmu.exitInitializationMode()

    def _log(self, env, status, category, message):
        self.statuses.append(status)
        self.messages.append(message.decode())

    def set(self, **values):
        for name, value in values.items():
            v = self.vars[name]
            setter = {"Float64": self.fmu.setFloat64, "Int32": self.fmu.setInt32,
                      "Enumeration": self.fmu.setInt64, "Boolean": self.fmu.setBoolean,
                      "String": self.fmu.setString}[v.type]  # fmt: skip
            setter([v.valueReference], [value])

    def get(self, name):
        v = self.vars[name]
        getter = {"Float64": self.fmu.getFloat64, "Int32": self.fmu.getInt32,
                  "Enumeration": self.fmu.getInt64, "Boolean": self.fmu.getBoolean,
                  "String": self.fmu.getString}[v.type]  # fmt: skip
        return getter([v.valueReference])[0]

    def step(self, h, values=None):
        self.set(**(values or {}))
        event, terminate, early, last = self.fmu.doStep(self.time, h)
        assert not (event or terminate or early)
        self.time = self.time + h
        assert last == pytest.approx(self.time, rel=1e-12, abs=1e-15)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


OUTPUTS = ("contact_force", "wheel_displacement_out", "rail_displacement",
           "sleeper_displacement", "position", "contact_loss")  # fmt: skip
STATE_OUTPUTS = OUTPUTS + ("wheel_velocity",)


def signals(t):
    """Smooth inputs of time: irregularity (m), static load (N), wheel displacement (m)."""
    zr = 40e-6 * np.sin(2 * np.pi * 80.0 * t) + 15e-6 * np.sin(2 * np.pi * 310.0 * t)
    p0 = P0 + 8e3 * np.sin(2 * np.pi * 25.0 * t)
    zw = 7.6e-4 * np.minimum(t / 0.005, 1.0) + 20e-6 * np.sin(2 * np.pi * 150.0 * t)
    return zr, p0, zw


def run_pair(unzipdir, green, *, coupling, initial, law="hertz", k_lin=0.0, start=0.0,
             n_comm=60, sub=5):  # fmt: skip
    """Run the FMU (n_comm steps of `sub` dt, inputs held over each step) and the Python
    stepper on the same per-sub-step inputs; return both output series."""
    u = np.array(signals(np.arange(n_comm) * sub * DT))  # (3, n_comm)
    if coupling == "wheel":
        u[2] = 0.0
    names = ("irregularity", "static_load", "wheel_displacement")
    params = dict(coupling=int(coupling == "displacement"),
                  initial_state=int(initial == "preloaded"), contact_law=int(law == "linear"),
                  linear_stiffness=k_lin, start_position=start)  # fmt: skip
    drv = Driver(unzipdir, inputs=dict(zip(names, u[:, 0], strict=True)), **params)
    fmu_out = {name: [drv.get(name)] for name in OUTPUTS}
    for c in range(n_comm):
        drv.step(sub * DT, dict(zip(names, u[:, c], strict=True)))
        for name in OUTPUTS:
            fmu_out[name].append(drv.get(name))
    drv.close()
    held = np.repeat(u, sub, axis=1)  # each step's value at its start, for every sub-step
    stepper = Stepper(
        green, Wheel(MASS, float(u[1, 0])), Contact(CH, k_lin or None), coupling=coupling,
        contact_law=law, start=start, initial=initial, sleeper=True,
    )  # fmt: skip
    stepper.reset(initial, roughness=u[0, 0])
    py0 = (stepper.force, stepper.wheel_displacement, stepper.rail_displacement,
           stepper.sleeper_displacement, stepper.position)  # fmt: skip
    res = stepper.advance(
        roughness=held[0],
        static_load=held[1] if coupling == "wheel" else None,
        wheel_displacement=held[2] if coupling == "displacement" else None,
    )
    take = np.arange(sub - 1, n_comm * sub, sub)
    keys = ("force", "wheel_displacement", "rail_displacement", "sleeper_displacement",
            "position")  # fmt: skip
    py = {
        name: np.r_[py0[i], res[key][take]]
        for i, (name, key) in enumerate(zip(OUTPUTS[:-1], keys, strict=True))
    }
    py["contact_loss"] = np.r_[py0[0] == 0.0,
                               (res["force"] == 0.0).reshape(n_comm, sub).any(axis=1)]  # fmt: skip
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


def test_model_description(fmu_path, fmu2_path, green):
    md = read_model_description(str(fmu_path))
    assert md.fmiVersion == "3.0"
    cs = md.coSimulation
    assert cs.modelIdentifier == "WheelRailTrack"
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize and not cs.needsExecutionTool
    assert cs.maxOutputDerivativeOrder == 0
    assert not cs.hasEventMode and not cs.providesIntermediateUpdate
    assert not cs.mightReturnEarlyFromDoStep
    assert float(cs.fixedInternalStepSize) == DT  # fmpy keeps the string
    md2 = read_model_description(str(fmu2_path))
    assert md.guid == md2.guid  # instantiationToken: the same identity
    v3 = {x.name: x for x in md.modelVariables}
    v2 = {x.name: x for x in md2.modelVariables}
    assert v3["time"].causality == "independent" and v3["time"].valueReference == VR_TIME
    assert set(v3) - {"time"} == set(v2)
    types = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration",
             "Boolean": "Boolean", "String": "String"}  # fmt: skip
    for name, b in v2.items():
        a = v3[name]
        assert a.type == types[b.type], name
        for attr in ("valueReference", "causality", "variability", "unit", "declaredType",
                     "min", "start"):  # fmt: skip
            x, y = getattr(a, attr), getattr(b, attr)
            if attr == "declaredType":
                x, y = x and x.name, y and y.name
            assert x == y, (name, attr, x, y)
    assert int(v3["n_lags"].start) == green.n_lags == 501
    assert [u.variable.valueReference for u in md.outputs] == [10, 11, 12, 13, 14, 15, 50]
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
    assert {"binaries/x86_64-linux/WheelRailTrack.so", "resources/green.bin",
            "sources/model.c", "sources/model.h", "sources/fmi3Functions.c",
            "sources/cosimulation.c", "sources/cosimulation.h", "sources/config.h",
            "sources/buildDescription.xml"} <= names  # fmt: skip
    assert "sources/fmi2Functions.c" not in names
    (config,) = md.buildConfigurations
    assert config.modelIdentifier == "WheelRailTrack"
    assert config.sourceFileSets[0].sourceFiles == ["model.c", "cosimulation.c",
                                                    "fmi3Functions.c"]


def test_string_and_constants(unzipped):
    drv = Driver(unzipped, initialize=False)
    assert drv.get("profile_file") == ""
    assert len(drv.get("parameter_hash")) == 64
    assert drv.get("n_positions") == 250 and drv.get("n_lags") == 501
    assert drv.get("dt") == DT and drv.get("speed") == 24.0
    assert drv.get("coupling") == 0 and drv.get("static_load") == P0
    assert drv.fmu.getFloat64([VR_TIME])[0] == 0.0
    drv.fmu.freeInstance()


# ------------------------------------------------------------------ through fmpy.simulate_fmu


def test_simulate_smooth_rail_load_ramp(fmu_path, fmu2_path, green):
    """Smooth rail, P0(t) a ramp held over 1 ms steps: FMI 3 = FMI 2 = the Python stepper."""
    t_end, h = 0.05, 1e-3
    ramp = np.array([(-1.0, P0 - 1e5), (1.0, P0 + 1e5)],
                    dtype=[("time", float), ("static_load", float)])  # fmt: skip
    kw = dict(stop_time=t_end, output_interval=h, input=ramp,
              output=["contact_force", "rail_displacement", "contact_loss"])  # fmt: skip
    res3 = fmpy.simulate_fmu(str(fmu_path), **kw)
    res2 = fmpy.simulate_fmu(str(fmu2_path), **kw)
    every = round(h / DT)
    n = round(t_end / DT)
    t_comm = np.arange(n // every) * h
    p0 = np.interp(t_comm, ramp["time"], ramp["static_load"])  # what fmpy sets at t_comm
    stepper = Stepper(green, Wheel(MASS, P0), Contact(CH, None), sleeper=False,
                      initial="preloaded")  # the default experiment  # fmt: skip
    out = stepper.advance(static_load=np.repeat(p0, every))
    force = np.r_[P0, out["force"][every - 1 :: every]]
    assert res3["contact_force"].shape == force.shape
    scale = np.max(np.abs(force))
    assert np.max(np.abs(res3["contact_force"] - force)) <= SIM_RTOL * scale
    assert force[-1] > 50e3  # the load is on
    for name in ("contact_force", "rail_displacement", "contact_loss"):
        np.testing.assert_array_equal(res3[name], res2[name], err_msg=name)


def test_simulate_wheel_flat(fmu_path, fmu2_path, green):
    """A 0.35 mm x 60 mm flat at mid span as the irregularity input, sampled per dt."""
    flat = Indentation(depth=0.35e-3, length=0.06, centre=0.9)
    n = round(0.06 / DT)
    t = np.arange(n) * DT
    signal = np.array(list(zip(t, flat(np.arange(1, n + 1) * STEP), strict=True)),
                      dtype=[("time", float), ("irregularity", float)])  # fmt: skip
    kw = dict(stop_time=n * DT, output_interval=DT, input=signal, start_values={"initial_state": 1},
              output=["contact_force", "contact_loss"])  # fmt: skip
    res3 = fmpy.simulate_fmu(str(fmu_path), **kw)
    res2 = fmpy.simulate_fmu(str(fmu2_path), **kw)
    stepper = Stepper(green, Wheel(MASS, P0), Contact(CH, None), initial="preloaded")
    out = stepper.advance(n, excitation=flat)
    force = np.r_[P0, out["force"]]
    scale = np.max(force)
    assert np.max(np.abs(res3["contact_force"] - force)) <= SIM_RTOL * scale
    assert np.max(np.abs(res3["contact_force"] - res2["contact_force"])) <= SIM_RTOL * scale
    assert scale > 150e3
    np.testing.assert_array_equal(res3["contact_loss"][1:], out["force"] == 0.0)
    np.testing.assert_array_equal(res3["contact_loss"], res2["contact_loss"])


# ------------------------------------------------------------------ step by step


@pytest.mark.parametrize("coupling", ["wheel", "displacement"])
@pytest.mark.parametrize("initial", ["rest", "preloaded"])
def test_step_by_step_hertz(unzipped, green, coupling, initial):
    fmu_out, py = run_pair(unzipped, green, coupling=coupling, initial=initial)
    assert_close(fmu_out, py)


def test_step_by_step_linear_mid_span(unzipped, green):
    fmu_out, py = run_pair(unzipped, green, coupling="wheel", initial="preloaded",
                           law="linear", k_lin=1.028e9, start=0.3, sub=7)  # fmt: skip
    assert fmu_out["position"][0] == 0.3
    assert_close(fmu_out, py)


def test_start_time(unzipped):
    drv = Driver(unzipped, start_time=2.5)
    drv.step(10 * DT)
    assert drv.fmu.getFloat64([VR_TIME])[0] == pytest.approx(2.5 + 10 * DT, rel=1e-15)
    with pytest.raises(FMICallException):
        drv.fmu.doStep(10 * DT, DT)  # not the FMU's time
    assert any("currentCommunicationPoint" in m for m in drv.messages)
    drv.close()


# ------------------------------------------------------------------ FMU state


def _advance(drv, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        drv.step(3 * DT, {"irregularity": float(rng.normal(0, 20e-6))})
        out.append([drv.get(name) for name in STATE_OUTPUTS])
    return np.array(out, dtype=float)


def test_get_set_fmu_state(unzipped):
    drv = Driver(unzipped, initial_state=1)
    _advance(drv, 20, seed=1)
    state = drv.fmu.getFMUState()
    t_saved = drv.time
    first = _advance(drv, 30, seed=2)
    drv.fmu.setFMUState(state)
    drv.time = t_saved
    np.testing.assert_array_equal(first, _advance(drv, 30, seed=2))
    blob = drv.fmu.serializeFMUState(state)
    drv.fmu.freeFMUState(state)
    restored = drv.fmu.deserializeFMUState(blob)
    drv.fmu.setFMUState(restored)
    drv.time = t_saved
    np.testing.assert_array_equal(first, _advance(drv, 30, seed=2))
    drv.fmu.freeFMUState(restored)
    with pytest.raises(FMICallException):  # another state's bytes
        drv.fmu.deserializeFMUState(blob[:-8])
    assert any("deSerializeFMUstate" in m for m in drv.messages)
    drv.close()


def test_reset_returns_to_start(unzipped):
    drv = Driver(unzipped, initial_state=0)
    first = _advance(drv, 10, seed=3)
    drv.fmu.reset()
    assert drv.get("initial_state") == 1  # the start values again (preloaded)
    drv.time = 0.0
    drv.set(initial_state=0)
    drv.fmu.enterInitializationMode(startTime=0.0)
    drv.fmu.exitInitializationMode()
    np.testing.assert_array_equal(first, _advance(drv, 10, seed=3))
    drv.close()


# ------------------------------------------------------------------ errors


def _raw_do_step(drv, t, h):
    """fmi3DoStep through ctypes without fmpy's exception: (status, outputs)."""
    f = drv.fmu.dll.fmi3DoStep
    flags = [fmi3Boolean(True) for _ in range(3)]
    last = fmi3Float64(-1.0)
    status = f(drv.fmu.component, fmi3Float64(t), fmi3Float64(h), fmi3Boolean(True),
               *(ctypes.byref(b) for b in flags), ctypes.byref(last))  # fmt: skip
    return status, [b.value for b in flags], last.value


@pytest.mark.parametrize("h", [1.5e-4, -1e-4, 0.0, math.nan, math.inf, 1e-4 * (1 + 1e-6)])
def test_bad_step_size(unzipped, h):
    drv = Driver(unzipped, initial_state=1)
    drv.step(DT)
    before = [drv.get(name) for name in OUTPUTS]
    status, flags, last = _raw_do_step(drv, drv.time, h)
    assert status == FMI3_ERROR
    assert flags == [False, False, False]
    assert last == pytest.approx(DT, rel=1e-12)  # nothing advanced
    assert any("multiple of dt" in m for m in drv.messages)
    assert FMI3_ERROR in drv.statuses
    assert [drv.get(name) for name in OUTPUTS] == before
    drv.step(DT)  # still usable
    drv.close()


@pytest.mark.parametrize(("name", "value"), [("irregularity", math.nan),
                                             ("static_load", math.inf),
                                             ("wheel_displacement", -math.inf),
                                             ("static_load", -1.0)])  # fmt: skip
def test_bad_input(unzipped, name, value):
    drv = Driver(unzipped, initial_state=1)
    undisturbed = Driver(unzipped, initial_state=1)
    for d in (drv, undisturbed):
        d.step(5 * DT)
    drv.set(**{name: value})
    status, _, last = _raw_do_step(drv, drv.time, DT)
    assert status == FMI3_ERROR and last == pytest.approx(5 * DT, rel=1e-12)
    assert any(name in m for m in drv.messages)
    drv.set(**{name: P0 if name == "static_load" else 0.0})
    for d in (drv, undisturbed):
        d.step(5 * DT)
    assert [drv.get(n) for n in OUTPUTS] == [undisturbed.get(n) for n in OUTPUTS]
    drv.close()
    undisturbed.close()


def test_do_step_before_initialization(unzipped):
    drv = Driver(unzipped, initialize=False)
    with pytest.raises(FMICallException):
        drv.fmu.doStep(0.0, DT)
    assert any("not initialized" in m for m in drv.messages)
    drv.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        drv.fmu.doStep(0.0, DT)
    with pytest.raises(FMICallException):  # twice
        drv.fmu.enterInitializationMode()
    drv.fmu.exitInitializationMode()
    drv.step(DT)
    drv.close()


def test_bad_access(unzipped):
    drv = Driver(unzipped, initialize=False, start_position=0.001)  # not a multiple of V dt
    drv.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        drv.fmu.exitInitializationMode()
    assert any("start_position" in m for m in drv.messages)
    drv.fmu.freeInstance()
    drv = Driver(unzipped)
    fmu = drv.fmu
    bad = [
        lambda: drv.set(wheel_mass=600.0),  # a fixed parameter while stepping
        lambda: fmu.setInt64([40], [2]),  # not an item
        lambda: fmu.setInt64([40], [2**40]),
        lambda: drv.set(n_lags=3),  # a constant
        lambda: drv.set(dt=1.0),
        lambda: fmu.setFloat64([VR_TIME], [1.0]),  # the independent variable
        lambda: fmu.getFloat64([40]),  # an enumeration is an Int64
        lambda: fmu.getInt32([40]),
        lambda: fmu.getInt64([43]),  # n_positions is an Int32
        lambda: fmu.getFloat64([999]),
        lambda: fmu.getFloat32([10]),  # no Float32 variables
        lambda: fmu.getFloat64([10, 11], nValues=1),  # scalars only
        lambda: fmu.setBoolean([50], [True]),  # an output
        lambda: fmu.getOutputDerivatives([10], [1]),
        lambda: fmu.enterEventMode(),
        lambda: fmu.enterStepMode(),
        lambda: fmu.enterConfigurationMode(),
    ]
    for call in bad:
        n = len(drv.messages)
        with pytest.raises(FMICallException):
            call()
        assert len(drv.messages) > n  # each with a logged reason
    drv.step(DT)  # still usable
    drv.close()


def test_instantiation_refused(unzipped, tmp_path):
    md = read_model_description(str(unzipped))
    messages = []

    def log(env, status, category, message):
        messages.append(message.decode())

    fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="WheelRailTrack")
    with pytest.raises(Exception, match="instantiate"):
        fmu.instantiate(eventModeUsed=True, logMessage=log)
    assert any("event mode" in m for m in messages)
    me = FMU3Model(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="WheelRailTrack")
    with pytest.raises(Exception, match="instantiate"):
        me.instantiate(logMessage=log)
    assert any("Co-Simulation only" in m for m in messages)
    wrong = FMU3Slave(guid="{00000000-0000-0000-0000-000000000000}",
                      unzipDirectory=str(unzipped), modelIdentifier="WheelRailTrack")  # fmt: skip
    with pytest.raises(Exception, match="instantiate"):
        wrong.instantiate(logMessage=log)
    assert any("wrong GUID" in m for m in messages)
    target = tmp_path / "copy"
    shutil.copytree(unzipped, target)
    (target / "resources" / "green.bin").unlink()
    missing = FMU3Slave(guid=md.guid, unzipDirectory=str(target), modelIdentifier="WheelRailTrack")
    with pytest.raises(Exception, match="instantiate"):
        missing.instantiate(logMessage=log)
    assert any("green.bin" in m for m in messages)


def test_logger_plain_text(unzipped):
    # the FMI 3 message is not a format string: '%' is passed as it is
    drv = Driver(unzipped, initialize=False, profile_file="/nonexistent/100%.csv")
    drv.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        drv.fmu.exitInitializationMode()
    assert any("100%.csv" in m and "%%" not in m for m in drv.messages), drv.messages
    drv.fmu.freeInstance()


# ------------------------------------------------------------------ the build


def test_build_errors(green, tmp_path):
    for version in (4, True, "3"):
        with pytest.raises(ValueError, match="fmi_version"):
            fmu_build.build_fmu(green, tmp_path / "x.fmu", fmi_version=version)
    assert not (tmp_path / "x.fmu").exists()


def test_missing_template(green, tmp_path, monkeypatch):
    src = Path(fmu_build.fmu_source_dir())
    copy = tmp_path / "fmu"
    shutil.copytree(src, copy)
    (copy / "track" / "modelDescription3.xml.in").unlink()
    monkeypatch.setenv("WHEELRAIL_FMU_SOURCES", str(copy))
    with pytest.raises(RuntimeError, match="modelDescription3.xml.in"):
        fmu_build.build_fmu(green, tmp_path / "x.fmu", fmi_version=3)
    fmu_build.build_fmu(green, tmp_path / "x.fmu", fmi_version=2)  # FMI 2 does not need it


def test_cli_fmu3(green, tmp_path, capsys):
    from wheelrail_ros import cli
    from wheelrail_ros.cli import fmu as cli_fmu
    path = tmp_path / "g.npz"
    green.save(path)
    out = tmp_path / "cli3.fmu"
    assert cli_fmu.main(["--green", str(path), "--fmi-version", "3", "-o", str(out)]) == 0
    assert "FMI 3.0" in capsys.readouterr().out
    assert validate_fmu(str(out)) == []
    assert read_model_description(str(out)).fmiVersion == "3.0"
    assert cli_fmu.main(["--green", str(path), "--fmi-version", "4", "-o", str(out)]) == 2
    out.unlink()
    assert cli.main(["fmu", "--green", str(path), "-o", str(out), "--fmi-version", "3"]) == 0
    assert zipfile.is_zipfile(out)
