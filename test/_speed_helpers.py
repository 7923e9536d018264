"""Shared by the varying-speed tests: the hard braking case against the exact route."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import speed_rows as sr
from wheelrail_ros.model import vehicle_stepper as vs


def braking_errors(
    model, table, offsets, providers: dict[str, Callable[[], object]], n: int = 600
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Braking at 10 m/s^2 from 30 m/s over a 27 mm corrugation (~1.1 kHz at 30 m/s).

    Returns the reference's dynamic force (std over the last two thirds, per wheel) and,
    per provider, the std of its force error against the exact route
    (:class:`~wheelrail_ros.model.speed_rows.ExactRows`) relative to it.
    """
    t = (1 + np.arange(n)) * table.dt
    x = 30.0 * t - 5.0 * t**2
    corr = ex.Sine(wavelength=0.027, amplitude=12e-6)

    def run(rows):  # noqa: ANN001, ANN202
        s = vs.VehicleStepper(rows, model.wheel, model.contact, initial="preloaded", speed=30.0)
        return s.advance(position=x, excitation=corr)["force"]

    ref = run(sr.ExactRows(table, offsets, (25.0, 30.0)))
    tail = slice(n // 3, None)
    dyn = ref[tail].std(axis=0)
    return dyn, {name: (run(make()) - ref)[tail].std(axis=0) / dyn
                 for name, make in providers.items()}  # fmt: skip
