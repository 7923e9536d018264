"""Benchmark of the time stepping (section 4) on the default Green matrix (not a test).

The default matrix: UIC60, 24 m/s, dt 25 us, memory 0.1 s (1000 x 4001; each
step streams one 4001-lag row, 32 kB, per history sum). Measured, best of
``--repeats`` (3):

* batch: ``Stepper.advance`` over 1 s of simulated time (40000 steps), preloaded,
  smooth rail: steps/s and the real-time factor (simulated s per wall s), for each
  weight representation (``weights="exact"``, the path before; ``"shaped16"``, the
  default; float32 from lag 1), with wall and CPU time (the machine is shared);
* the same with ``sleeper=True`` (a second history sum per step);
* ``simulate()`` (chunked advance, excitation evaluated up front, result arrays);
* ``Stepper.step()`` one call per step (the co-simulation path), over
  ``--step-seconds`` (0.1 s, 4000 steps).

The first call compiles the numba kernels (or loads them from numba's cache);
it is timed separately and excluded from the figures.

Run against the source tree::

    PYTHONPATH=. python bench/bench_stepper.py [--green FILE.npz]

Without ``--green`` the matrix comes from the cache (computed once, ~12 s).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters, simulation, stepper


def _best(fn, repeats: int, clock=time.perf_counter) -> float:  # noqa: ANN001
    best = float("inf")
    for _ in range(repeats):
        start = clock()
        fn()
        best = min(best, clock() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--green", default=None, help="a default Green matrix .npz file")
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated time, s (1)")
    parser.add_argument("--step-seconds", type=float, default=0.1, help="for step(), s (0.1)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    try:
        import numba

        numba_version = numba.__version__
    except ImportError:  # pragma: no cover
        numba_version = "not installed (pure Python kernels)"
    print(f"python {platform.python_version()}, numpy {np.__version__}, numba {numba_version}")
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    print(f"cpu count {os.cpu_count()} (usable {affinity}); {platform.machine()}")
    print(f"numba kernels: {'yes' if stepper.HAVE_NUMBA else 'no'}")
    print("load average", " ".join(f"{v:.2f}" for v in os.getloadavg()), "(shared machine)")

    model = parameters.preset("uic60")
    settings = gm.GreenMatrixSettings()
    start = time.perf_counter()
    if args.green:
        matrix = gm.load_green_matrix(args.green, model.track, settings)
        where = args.green
    else:
        matrix, where = gm.cached_green_matrix(model.track, settings)
    print(f"green matrix {matrix.rail.shape} from {where}: {time.perf_counter() - start:.2f} s")
    dt = settings.dt
    n = round(args.seconds / dt)

    start = time.perf_counter()
    s = stepper.Stepper(matrix, model.wheel, model.contact, initial="preloaded")
    s.advance(10)
    s.step(0.0)
    print(f"first calls (compile or numba cache load): {time.perf_counter() - start:.2f} s")

    def report(label: str, seconds: float, steps: int, simulated: float) -> None:
        print(
            f"{label:<34} {seconds:8.3f} s  {steps / seconds:10.0f} steps/s  "
            f"{simulated / seconds:6.2f} x real time"
        )

    print(f"\n{n} steps = {args.seconds:g} s simulated, best of {args.repeats}:")
    for sleeper in (False, True):
        for weights, kw in (("exact", {}), ("shaped16", {}), ("mixed", {"tail_float32_after": dt})):
            s = stepper.Stepper(
                matrix, model.wheel, model.contact, initial="preloaded", sleeper=sleeper,
                weights=weights, **kw,
            )  # fmt: skip

            def batch(s=s) -> None:
                s.reset()
                s.advance(n)

            t = _best(batch, args.repeats)
            cpu = _best(batch, args.repeats, clock=time.process_time)
            report(f"advance, {weights}, sleeper={sleeper}", t, n, args.seconds)
            print(f"{'':34} CPU {cpu:8.3f} s  {args.seconds / cpu:6.2f} x real time (CPU)")

    def whole() -> None:
        simulation.simulate(matrix, model.wheel, model.contact, args.seconds)

    t = _best(whole, args.repeats)
    report("simulate() (chunks, result arrays)", t, n, args.seconds)

    m = round(args.step_seconds / dt)
    s = stepper.Stepper(matrix, model.wheel, model.contact, initial="preloaded")

    def steps() -> None:
        s.reset()
        for _ in range(m):
            s.step(0.0)

    t = _best(steps, args.repeats)
    report(f"step() x {m}", t, m, args.step_seconds)
    print("load average", " ".join(f"{v:.2f}" for v in os.getloadavg()))


if __name__ == "__main__":
    main()
