"""Varying speed (issue 20): the two routes against each other, stepping speed and memory.

``python bench/bench_variable_speed.py [--quick]``: on the default track and matrix
settings (dt 25 us, memory 0.1 s, band 2872 Hz, 16 nodes),

1. accuracy: a wheel braking from 30 m/s at 2, 5 and 10 m/s^2 over a 27 mm / 12 um
   corrugation (about 1.1 kHz at 30 m/s, the pinned-pinned resonance: the hard case);
   the exact route (rows g(x_n, x_{n-m}, m dt) per step from the Green table) is the
   reference for the quasi-static route with one block (the matrix at the present
   speed) and with the default lag blocks (each block at its effective speed), for
   several position grids and speed steps. Errors over the samples after T/3.
2. speed: real-time factor of the stepping (the Stepper at constant speed and the
   speed rows braking 30 -> 26 m/s), best of 4 blocks of 8000 steps, with the load.
3. memory: the weights held, against the constant-speed Stepper's.

Prints one line per case and the load average (the machine is shared).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import green_table as gt
from wheelrail_ros.model import parameters
from wheelrail_ros.model import speed_rows as sr
from wheelrail_ros.model import stepper as st
from wheelrail_ros.model import vehicle_stepper as vs


def accuracy(model, table, duration: float, accelerations, grids) -> None:  # noqa: ANN001
    """Part 1."""
    s = table
    n = round(duration / s.dt)
    t = (1 + np.arange(n)) * s.dt
    corr = ex.Sine(wavelength=0.027, amplitude=12e-6)
    for a in accelerations:
        x = 30.0 * t + 0.5 * a * t**2
        v_end = 30.0 + a * duration

        def run(rows, x=x):  # noqa: ANN001, ANN202
            stp = vs.VehicleStepper(rows, model.wheel, model.contact, initial="preloaded",
                                    speed=30.0)  # fmt: skip
            return stp.advance(position=x, excitation=corr)["force"][:, 0]

        t0 = time.perf_counter()
        ref = run(sr.ExactRows(table, (0.0,), (v_end, 30.0)))
        tail = slice(n // 3, None)
        dyn = ref[tail].std()
        print(f"a = {a:g} m/s^2, 30 -> {v_end:g} m/s over {duration:g} s: exact route "
              f"{time.perf_counter() - t0:.1f} s, dynamic RMS {dyn:.0f} N, peak "
              f"{ref.max():.0f} N", flush=True)  # fmt: skip
        for blocks, npb, dv in grids:
            rows = sr.SpeedRows(table, (0.0,), sr.speed_grid(v_end, 30.0, dv), rows_per_bay=npb,
                                blocks=blocks)  # fmt: skip
            e = (run(rows) - ref)[tail]
            name = "quasi-static, 1 block" if not blocks else f"{len(blocks) + 1} lag blocks"
            print(f"  {name:22s} N_p {npb:4d} dV {dv:3g} m/s: RMS error {e.std():7.2f} N = "
                  f"{100 * e.std() / dyn:.3f} % of the dynamic RMS, max {np.abs(e).max():7.1f} "
                  f"N = {100 * np.abs(e).max() / ref.max():.3f} % of the peak", flush=True)


def speed_and_memory(model, table, green) -> None:  # noqa: ANN001
    """Parts 2 and 3: wall and CPU time per step (best of 4 blocks), the weights held."""
    from wheelrail_ros.model import vehicle_green as vg

    n = 8000
    dt = table.dt
    t = (1 + np.arange(2 * n)) * dt
    x = 30.0 * t - t**2  # braking at 2 m/s^2

    def bench(make, label, pos=True):  # noqa: ANN001, ANN202
        best = cpu = float("inf")
        for _ in range(4):
            stp = make()
            stp.advance(position=x[:n]) if pos else stp.advance(n)
            t0, c0 = time.perf_counter(), time.process_time()
            stp.advance(position=x[n:]) if pos else stp.advance(n)
            best = min(best, time.perf_counter() - t0)
            cpu = min(cpu, time.process_time() - c0)
        print(f"  {label:48s} wall {best / n * 1e6:6.2f} us/step {dt * n / best:5.1f}x, CPU "
              f"{cpu / n * 1e6:6.2f} us/step {dt * n / cpu:5.1f}x real time", flush=True)

    w, c = model.wheel, model.contact
    bogie, _ = vg.cached_vehicle_green(model.track, green.settings, (0.0, 2.5), green=green)
    print("stepping (load before: " + " ".join(f"{v:.2f}" for v in os.getloadavg()) + ")")
    for weights in ("exact", "shaped16"):
        bench(lambda weights=weights: st.Stepper(green, w, c, initial="preloaded",
                                                 weights=weights),
              f"Stepper, 24 m/s, {weights}", pos=False)  # fmt: skip
        bench(lambda weights=weights: vs.VehicleStepper(bogie, w, c, initial="preloaded",
                                                        weights=weights),
              f"two wheels 2.5 m apart, 24 m/s, {weights}", pos=False)  # fmt: skip
    for offsets in ((0.0,), (0.0, 2.5)):
        rows = sr.SpeedRows(table, offsets, sr.speed_grid(20.0, 30.0, 2.0), weights="shaped16")
        bench(lambda rows=rows: vs.VehicleStepper(rows, w, c, initial="preloaded", speed=30.0),
              f"speed rows, {len(offsets)} wheel(s), braking 30 -> 26 m/s")  # fmt: skip
        print(f"  memory: {rows.nbytes / 1e6:.1f} MB of shaped16 weights for 20 .. 30 m/s "
              f"({rows.speeds.size} speeds, {len(rows.deltas)} offsets)")  # fmt: skip
    for weights in ("exact", "mixed", "shaped16"):
        kw = {"tail_float32_after": 0.01} if weights == "mixed" else {}
        one = st.Stepper(green, w, c, weights=weights, **kw)
        rows = sr.SpeedRows(table, (0.0,), sr.speed_grid(20.0, 30.0, 2.0), weights=weights)
        print(f"  memory, {weights}: speed rows 20 .. 30 m/s {rows.nbytes / 1e6:.1f} MB, the "
              f"constant-speed Stepper {one.rail_rows.nbytes / 1e6:.1f} MB")  # fmt: skip
    print("load after: " + " ".join(f"{v:.2f}" for v in os.getloadavg()))


def main() -> None:
    """Measure and print."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="one acceleration, fewer grids")
    p.add_argument("--part", choices=("all", "accuracy", "speed"), default="all")
    args = p.parse_args()
    model = parameters.preset("uic60")
    s = gm.GreenMatrixSettings()
    table = gt.green_table(model.track, s.dt, s.memory, s.fmax_hz, s.df_hz, s.nodes,
                           2.5 + 30.0 * s.memory + 0.6)  # fmt: skip
    if args.part in ("all", "accuracy"):
        blocks = sr.DEFAULT_BLOCKS
        grids = [((), 250, 2.0), (blocks, 250, 2.0), (blocks, 500, 2.0), (blocks, 250, 1.0),
                 (blocks, 250, 5.0)]  # fmt: skip
        accel = (-10.0,) if args.quick else (-2.0, -5.0, -10.0)
        accuracy(model, table, 0.15, accel, grids[:2] if args.quick else grids)
    if args.part in ("all", "speed"):
        green, _ = gm.cached_green_matrix(model.track, s)
        speed_and_memory(model, table, green)


if __name__ == "__main__":
    main()
