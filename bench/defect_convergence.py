"""Convergence in dt of a support defect's effect on the contact force (docs/defects.md).

Run ``python bench/defect_convergence.py [--dts 2e-4,1e-4,5e-5] [--ref 1.25e-5]``.
At 24 m/s on uic60, with the paper's band (2872 Hz), memory 0.05 s and the default
zone, a preloaded wheel rolls from -2.4 m to +2.4 m over the regular track and over
each defect at 0 m. The *effect* is the defective run's contact force less the
regular run's; each dt's effect is compared with the reference dt's at the coarse
run's steps. Prints one line per case and dt (largest error, N, and the observed
order between successive dt) and the load average.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from wheelrail_ros.model import defect_rows, defects, parameters
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import vehicle_green as vg
from wheelrail_ros.model.vehicle_stepper import VehicleStepper

MODEL = parameters.preset("uic60")
CASES = {
    "one void": [defects.Defect.voided(0.0)],
    "gap 0.5 mm": [defects.Defect(0.0, gap=5e-4)],
    "soft pad 2e7 N/m, 5e3 N s/m": [
        defects.Defect(0.0, {"pad.stiffness_z": 2e7, "pad.damping_z": 5e3})
    ],
}
SPEED, START, END = 24.0, -2.4, 2.4


def effects(dt: float, memory: float) -> dict[str, np.ndarray]:
    """The contact force's change by each case at one dt, per step (N)."""
    settings = gm.GreenMatrixSettings(speed=SPEED, dt=dt, memory=memory)
    green, _ = gm.cached_green_matrix(MODEL.track, settings)
    vehicle = vg.single_wheel(green)
    n = round((END - START) / (SPEED * dt))
    regular = VehicleStepper(vehicle, MODEL.wheel, MODEL.contact, start=START,
                             initial="preloaded").advance(n)["force"][:, 0]  # fmt: skip
    out = {}
    for name, dfs in CASES.items():
        rows = defect_rows.DefectRows.for_green(vehicle, MODEL.track, dfs)
        s = VehicleStepper(rows, MODEL.wheel, MODEL.contact, start=START, initial="preloaded",
                           laws=rows.laws)  # fmt: skip
        out[name] = s.advance(n)["force"][:, 0] - regular
    return out


def main() -> None:
    """Measure and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dts", default="2e-4,1e-4,5e-5", help="the dt compared, s")
    parser.add_argument("--ref", type=float, default=1.25e-5, help="the reference dt, s")
    parser.add_argument("--memory", type=float, default=0.05, help="memory, s")
    args = parser.parse_args()
    dts = [float(v) for v in args.dts.split(",")]
    t0, cpu0 = time.perf_counter(), time.process_time()
    ref = effects(args.ref, args.memory)
    runs = {dt: effects(dt, args.memory) for dt in dts}
    for name in CASES:
        size = np.abs(ref[name]).max()
        errors = []
        for dt in dts:
            k = round(dt / args.ref)
            errors.append(np.abs(runs[dt][name] - ref[name][k - 1 :: k]).max())
        orders = [math.log2(a / b) for a, b in zip(errors, errors[1:], strict=False)]
        print(f"{name} (effect {size:.1f} N): "
              + ", ".join(f"dt {dt * 1e3:g} ms {e:.2f} N" for dt, e in zip(dts, errors,
                                                                         strict=True))
              + "; observed order " + ", ".join(f"{o:.2f}" for o in orders))  # fmt: skip
    print(f"wall {time.perf_counter() - t0:.1f} s, CPU {time.process_time() - cpu0:.1f} s, "
          f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
