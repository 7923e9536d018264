"""Benchmark: the bogie track FMU (``wheelrail fmu --wheels``) against VehicleStepper.

Two wheels 2.5 m apart on the cached default matrices (24 m/s, dt = 25 us, memory
0.1 s: 4 matrices of 1000 x 4001, 128 MB), 0.5 s simulated with doStep of 1 ms
(40 sub-steps) through the raw ctypes entry points, a small corrugation set per wheel
before every step, preloaded start; and the same inputs through
``VehicleStepper.advance`` (numba) in one call and per 1 ms. Best of ``--repeat``.

    PYTHONPATH=. python bench/bench_fmu_wheels.py [--duration 0.5] [--repeat 3]

Prints wall time per simulated second, the real-time factor and the largest force
difference between the FMU and the Python stepper (relative to the peak).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from ctypes import c_double, c_int, c_uint32, c_void_p
from pathlib import Path

import numpy as np


def _irregularity(t: np.ndarray, offsets: tuple[float, ...], speed: float) -> np.ndarray:
    x = speed * t[:, None] - np.asarray(offsets)[None, :]
    return 10e-6 * np.sin(2 * np.pi * x / 0.06)


def bench_fmu(path: Path, zr: np.ndarray, sub: int, dt: float, repeat: int):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    unzipdir = extract(path)
    md = read_model_description(unzipdir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    n_wheels = zr.shape[1]
    n_comm = zr.shape[0] // sub
    ins = (c_uint32 * n_wheels)(*[vr[f"wheel_{i}.irregularity"] for i in range(n_wheels)])
    outs = (c_uint32 * n_wheels)(*[vr[f"wheel_{i}.contact_force"] for i in range(n_wheels)])
    best, force = np.inf, np.empty((n_comm, n_wheels))
    for _ in range(repeat):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="WheelRailTrack")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        lib, comp = fmu.dll, c_void_p(fmu.component)
        lib.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
        values = (c_double * n_wheels)()
        h = sub * dt
        start = time.perf_counter()
        for c in range(n_comm):
            values[:] = list(zr[(c + 1) * sub - 1])
            lib.fmi2SetReal(comp, ins, n_wheels, values)
            lib.fmi2DoStep(comp, c * h, h, 1)
            lib.fmi2GetReal(comp, outs, n_wheels, values)
            force[c] = values[:]
        best = min(best, time.perf_counter() - start)
        fmu.terminate()
        fmu.freeInstance()
    return best, force


def bench_python(vehicle, wheel, contact, zr, sub, repeat):
    from wheelrail_ros.model.vehicle_stepper import VehicleStepper

    held = np.repeat(zr[sub - 1 :: sub], sub, axis=0)
    best_one, best_chunk = np.inf, np.inf
    for _ in range(repeat):
        s = VehicleStepper(vehicle, wheel, contact, initial="preloaded")
        start = time.perf_counter()
        res = s.advance(roughness=held)
        best_one = min(best_one, time.perf_counter() - start)
        s = VehicleStepper(vehicle, wheel, contact, initial="preloaded")
        start = time.perf_counter()
        for c in range(held.shape[0] // sub):
            s.advance(roughness=held[c * sub : (c + 1) * sub])
        best_chunk = min(best_chunk, time.perf_counter() - start)
    return best_one, best_chunk, res["force"][sub - 1 :: sub]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.5, help="simulated time, s (0.5)")
    ap.add_argument("--step", type=float, default=1e-3, help="communication step, s (1e-3)")
    ap.add_argument("--offsets", default="0,2.5", help="wheel offsets, m (0,2.5)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N (timings are noisy)")
    args = ap.parse_args()

    from wheelrail_ros.fmi.build import build_fmu
    from wheelrail_ros.model import parameters
    from wheelrail_ros.model.green_matrix import GreenMatrixSettings
    from wheelrail_ros.model.vehicle_green import cached_vehicle_green

    model = parameters.preset("uic60")
    offsets = tuple(float(a) for a in args.offsets.split(","))
    settings = GreenMatrixSettings()
    vehicle, _ = cached_vehicle_green(model.track, settings, offsets)
    dt = settings.dt
    sub = round(args.step / dt)
    n = round(args.duration / args.step) * sub
    zr = _irregularity(np.arange(1, n + 1) * dt, offsets, settings.speed)
    with tempfile.TemporaryDirectory() as tmp:
        path = build_fmu(vehicle, Path(tmp) / "bogie.fmu", wheel=model.wheel, contact=model.contact)
        t_fmu, f_fmu = bench_fmu(path, zr, sub, dt, args.repeat)
    t_one, t_chunk, f_py = bench_python(vehicle, model.wheel, model.contact, zr, sub, args.repeat)
    sim = n * dt
    print(f"{len(offsets)} wheels at {args.offsets} m, {len(vehicle.matrices)} matrices of "
          f"{vehicle.shape[0]} x {vehicle.shape[1]} ({vehicle.nbytes / 1e6:.0f} MB), "
          f"{sim:g} s simulated, doStep {args.step:g} s ({sub} sub-steps)")  # fmt: skip
    for name, t in (("FMU, raw ctypes per doStep", t_fmu),
                    ("VehicleStepper, one advance", t_one),
                    (f"VehicleStepper, advance({sub}) per step", t_chunk)):  # fmt: skip
        print(f"  {name:40s} {t / sim:8.4f} s per simulated s  {sim / t:6.2f}x real time")
    err = np.max(np.abs(f_fmu - f_py)) / np.max(np.abs(f_py))
    print(f"  FMU vs VehicleStepper: max force difference {err:.2e} of the peak")


if __name__ == "__main__":
    main()
