"""Batch stepping of a bogie (two wheels 2.5 m apart) against one wheel, default matrices.

``python bench/bench_vehicle.py``: real-time factors of ``advance`` (best of
several blocks of 4000 steps) for the single-wheel Stepper, the N-wheel stepper
with one wheel, and with two wheels in double and mixed precision and in "shaped16"
weights; the memory of the bogie's matrix file. Prints the load average: the machine is shared and
stepping is bound by memory bandwidth, so numbers vary by 2-4x.
"""

from __future__ import annotations

import dataclasses
import inspect
import os
import time

import numpy as np

from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters
from wheelrail_ros.model import stepper as st
from wheelrail_ros.model import vehicle_green as vg
from wheelrail_ros.model import vehicle_stepper as vs

BLOCK = 4000
REPEAT = 15


def best_us_per_step(stepper: object) -> float:
    """Best time per step over REPEAT blocks, us."""
    stepper.advance(BLOCK)  # type: ignore[attr-defined]  # compile and warm up
    best = float("inf")
    for _ in range(REPEAT):
        t = time.perf_counter()
        stepper.advance(BLOCK)  # type: ignore[attr-defined]
        best = min(best, time.perf_counter() - t)
    return best / BLOCK * 1e6


def main() -> None:
    """Measure and print."""
    model = parameters.preset("uic60")
    settings = gm.GreenMatrixSettings()
    green, _ = gm.cached_green_matrix(model.track, settings)
    bogie, path = vg.cached_vehicle_green(model.track, settings, (0.0, 2.5), green=green)
    print(f"bogie file {path.name}: {path.stat().st_size / 1e6:.1f} MB on disk, "
          f"{len(bogie.matrices)} matrices {bogie.shape}")  # fmt: skip
    w, c = model.wheel, model.contact
    cases = {
        "Stepper (1 wheel)": st.Stepper(green, w, c, initial="preloaded"),
        "VehicleStepper, 1 wheel": vs.VehicleStepper(vg.single_wheel(green), w, c),
        "VehicleStepper, 2 wheels, double": vs.VehicleStepper(bogie, w, c, initial="preloaded"),
        "VehicleStepper, 2 wheels, mixed": vs.VehicleStepper(
            bogie, w, c, initial="preloaded", precision="mixed"
        ),
    }
    if "weights" in inspect.signature(vs.VehicleStepper).parameters:
        cases["Stepper (1 wheel), shaped16"] = st.Stepper(
            green, w, c, initial="preloaded", weights="shaped16"
        )
        cases["VehicleStepper, 2 wheels, shaped16"] = vs.VehicleStepper(
            bogie, w, c, initial="preloaded", weights="shaped16"
        )
    # Diagnostic, not physics: the same 4 rows per step, all from the one 32 MB matrix,
    # to separate the cost of the rows from that of a working set 4 times as large.
    one = dataclasses.replace(
        bogie, matrices=bogie.matrices[:1], keys=bogie.keys[:1],
        pair_index=np.zeros((2, 2), dtype=np.int64),
    )  # fmt: skip
    cases["diagnostic: 4 rows/step from 1 matrix"] = vs.VehicleStepper(one, w, c)
    dt = settings.dt * 1e6
    for name, stepper in cases.items():
        us = best_us_per_step(stepper)
        print(f"{name:36s} {us:6.2f} us/step  {dt / us:5.1f}x real time")
    print("load average", " ".join(f"{v:.2f}" for v in os.getloadavg()))


if __name__ == "__main__":
    main()
