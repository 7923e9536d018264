"""Benchmark: the WheelRailTrack FMU against the Python (numba) stepper.

The default matrix (24 m/s, dt = 25 us, 1000 x 4001): 1 s simulated with doStep of
1 ms (40 sub-steps), a smooth rail plus a small corrugation input set before every
step, preloaded start, in every FMU precision (``--precisions``). Each sub-step streams
one weight row: 31 KiB in float64, 8.6 KiB in shaped16, 5.3 KiB in decimated.

    PYTHONPATH=. python bench/bench_fmu.py [--green /tmp/gm_default.npz] [--repeat 5]

Prints sub-steps per second and the real-time factor (simulated / wall time).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from ctypes import c_int as ctypes_int
from pathlib import Path

import numpy as np


def _load(path: str | None):
    from wheelrail_ros.model import parameters
    from wheelrail_ros.model.green_matrix import cached_green_matrix, load_green_matrix

    if path and Path(path).exists():
        return load_green_matrix(path)
    return cached_green_matrix(parameters.preset("uic60").track)[0]


def bench_fmu(fmu_path: Path, t_end: float, h: float, repeat: int):
    """Best wall times of the master loop through fmpy's wrappers and through the raw
    ctypes entry points (the FMU's cost with a C master's calls), and of one raw
    ``fmi2DoStep`` over the whole run (the C model alone, no master loop)."""
    from ctypes import c_double, c_uint32, c_void_p

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    unzipdir = extract(fmu_path)
    md = read_model_description(unzipdir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    n = round(t_end / h)
    best = {"fmpy": np.inf, "raw": np.inf, "one": np.inf}
    forces = np.empty(n)
    for _ in range(repeat):
        for mode in best:
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="WheelRailTrack")
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.setInteger([vr["initial_state"]], [1])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            zr, force = [vr["irregularity"]], [vr["contact_force"]]
            lib, comp = fmu.dll, c_void_p(fmu.component)
            zr_vr, f_vr = (c_uint32 * 1)(*zr), (c_uint32 * 1)(*force)
            value = (c_double * 1)()
            lib.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, ctypes_int]
            start = time.perf_counter()
            t = 0.0
            if mode == "one":
                if lib.fmi2DoStep(comp, 0.0, n * h, 1) != 0:
                    raise RuntimeError("doStep failed")
                n_loop = 0
            else:
                n_loop = n
            for k in range(n_loop):
                u = 20e-6 * np.sin(2 * np.pi * 200.0 * t)
                if mode == "fmpy":
                    fmu.setReal(zr, [u])
                    fmu.doStep(t, h)
                    forces[k] = fmu.getReal(force)[0]
                else:
                    value[0] = u
                    lib.fmi2SetReal(comp, zr_vr, 1, value)
                    if lib.fmi2DoStep(comp, t, h, 1) != 0:
                        raise RuntimeError("doStep failed")
                    lib.fmi2GetReal(comp, f_vr, 1, value)
                    forces[k] = value[0]
                t = (k + 1) * h
            best[mode] = min(best[mode], time.perf_counter() - start)
            fmu.terminate()
            fmu.freeInstance()
    return best, forces


def bench_python(green, t_end: float, h: float, repeat: int, weights: str | None = "exact"
                 ) -> tuple[float, float, np.ndarray]:  # fmt: skip
    from wheelrail_ros.model.parameters import Contact, Wheel
    from wheelrail_ros.model.stepper import Stepper

    n, sub = round(t_end / h), round(h / green.settings.dt)
    best_cosim = best_batch = np.inf
    forces = np.empty(n)
    for _ in range(repeat + 1):  # the first run compiles (numba cache)
        s = Stepper(green, Wheel(550.0, 100e3), Contact(11.86e10, None), initial="preloaded",
                    weights=weights)
        start = time.perf_counter()
        for k in range(n):
            zr = 20e-6 * np.sin(2 * np.pi * 200.0 * k * h)
            forces[k] = s.advance(roughness=np.full(sub, zr))["force"][-1]
        best_cosim = min(best_cosim, time.perf_counter() - start)
        s.reset()
        start = time.perf_counter()
        s.advance(n * sub)
        best_batch = min(best_batch, time.perf_counter() - start)
    return best_cosim, best_batch, forces


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--green", default="/tmp/gm_default.npz")
    ap.add_argument("--duration", type=float, default=1.0, help="simulated time, s (1)")
    ap.add_argument("--step", type=float, default=1e-3, help="communication step, s (1e-3)")
    ap.add_argument("--repeat", type=int, default=5, help="best of N (timings are noisy)")
    ap.add_argument("--precisions", default="float64,mixed,shaped16,decimated",
                    help="the FMU builds to time, comma-separated (float64 always runs)")
    args = ap.parse_args()

    from wheelrail_ros.fmi.build import build_fmu

    green = _load(args.green)
    n_g, n_t = green.rail.shape
    dt = green.settings.dt
    n_sub = round(args.duration / dt)
    print(f"matrix {n_g} x {n_t} (V = {green.settings.speed:g} m/s, dt = {dt:g} s), "
          f"{args.duration:g} s simulated = {n_sub} sub-steps, doStep {args.step:g} s")  # fmt: skip
    precisions = ["float64"] + [p for p in args.precisions.split(",") if p and p != "float64"]
    times, forces = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for precision in precisions:
            start = time.perf_counter()
            fmu = build_fmu(green, Path(tmp) / f"{precision}.fmu", precision=precision)
            print(f"build_fmu {precision}: {time.perf_counter() - start:.1f} s, "
                  f"{fmu.stat().st_size / 1e6:.1f} MB")  # fmt: skip
            times[precision], forces[precision] = bench_fmu(fmu, args.duration, args.step,
                                                            args.repeat)  # fmt: skip
    t_cosim, t_batch, f_py = bench_python(green, args.duration, args.step, args.repeat)
    _, t_default, _ = bench_python(green, args.duration, args.step, args.repeat, None)
    rows = [(f"{p} FMU via {how}", times[p][how]) for p in precisions
            for how in ("fmpy", "raw", "one")]  # fmt: skip
    rows += [("Python stepper, advance per 1 ms", t_cosim),
             ("Python stepper, one advance call", t_batch),
             ("Python default stepper, one call", t_default)]  # fmt: skip
    for label, t in rows:
        print(f"{label:36s} {t:7.3f} s  {n_sub / t:10.0f} steps/s  "
              f"{args.duration / t:6.1f} x real time")  # fmt: skip
    bandwidth = n_sub * n_t * 8 / times["float64"]["raw"] / 1e9
    print(f"float64 FMU matrix stream {bandwidth:.1f} GB/s")
    for p in precisions:
        rel = np.max(np.abs(forces[p] - f_py)) / np.max(np.abs(f_py))
        print(f"{p} FMU vs exact Python force: max rel. diff {rel:.2e}")


if __name__ == "__main__":
    main()
