"""The per-step inputs of :class:`~.vehicle_stepper.VehicleStepper`, checked before any step.

Irregularities, loads and wheel displacements per step and wheel, broadcast and
refused with a message naming the input, step and wheel when not finite.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from .excitation import Excitation
from .parameters import Contact, Wheel

Real = npt.NDArray[np.float64]


def step_inputs(
    lead: Real,
    offsets: Real,
    static_loads: Real,
    coupling: str,
    roughness: npt.ArrayLike | None,
    excitation: Excitation | None,
    wheel_excitation: Mapping[int, Excitation] | None,
    static_load: npt.ArrayLike | None,
    wheel_displacement: npt.ArrayLike | None,
) -> tuple[Real, Real, Real, Real]:
    """Check and broadcast the per-step inputs of N wheels; returns (x, z_r, P0, z_w), (K, N).

    ``lead``: the leading contact point at each step, m; the others are as
    :meth:`~.vehicle_stepper.VehicleStepper.advance`'s.
    """
    n = offsets.size
    n_steps = lead.size
    shape = (n_steps, n)

    def per_step(name: str, value: npt.ArrayLike) -> Real:
        arr = np.asarray(value, dtype=float)
        try:
            return np.ascontiguousarray(np.broadcast_to(arr, shape))
        except ValueError:
            raise ValueError(
                f"{name} has shape {arr.shape}; expected ({n_steps}, {n}) (steps, wheels)"
            ) from None

    if roughness is not None and excitation is not None:
        raise ValueError("give roughness or excitation, not both")
    x = lead[:, None] - offsets[None, :]
    if excitation is not None:
        zr = np.asarray(excitation(x), dtype=float).reshape(shape)
    elif roughness is not None:
        zr = per_step("roughness", roughness)
    else:
        zr = np.zeros(shape)
    if wheel_excitation:
        zr = zr.copy()
        for i, exc in wheel_excitation.items():
            if not 0 <= int(i) < n:
                raise ValueError(f"wheel excitation for wheel {i}: there are wheels 0..{n - 1}")
            zr[:, int(i)] += np.asarray(exc(x[:, int(i)]), dtype=float)
    p0 = (
        np.ascontiguousarray(np.broadcast_to(static_loads, shape))
        if static_load is None
        else per_step("static_load", static_load)
    )
    if coupling == "displacement":
        if wheel_displacement is None:
            raise ValueError("coupling 'displacement' needs wheel_displacement at every step")
        zw = per_step("wheel_displacement", wheel_displacement)
    else:
        if wheel_displacement is not None:
            raise ValueError("wheel_displacement is an input only in coupling 'displacement'")
        zw = np.zeros(shape)
    for name, arr in (("roughness", zr), ("static_load", p0), ("wheel_displacement", zw)):
        if not np.all(np.isfinite(arr)):
            k, i = np.argwhere(~np.isfinite(arr))[0]
            raise ValueError(
                f"{name} is not finite at step {k}, wheel {i} ({arr[k, i]!r}); "
                "nothing was advanced"
            )
    if np.any(p0 < 0.0):
        raise ValueError("static_load must be >= 0 N (downward); nothing was advanced")
    return x, np.ascontiguousarray(zr), p0, zw


def lead_trajectory(
    n_steps: int,
    x0: float,
    v0: float,
    dt: float,
    position: npt.ArrayLike | None,
    speed: npt.ArrayLike | None,
    grid: tuple[float, int, float] | None,
) -> tuple[Real, Real]:
    """Return the leading contact point (m) and the speed (m/s) of the next ``n_steps`` steps.

    From ``position`` (one per step), or ``speed`` (at each new time, integrated by
    the trapezoidal rule from ``v0``), or else ``v0`` held (on ``grid`` = (start,
    steps taken, V dt) exactly today's positions ``start + n V dt``).
    """
    if position is not None and speed is not None:
        raise ValueError("give the contact position or the speed per step, not both")
    if position is not None:
        x = np.asarray(position, dtype=float).reshape(-1)
        if x.size != n_steps:
            raise ValueError(f"position has {x.size} values for {n_steps} steps")
        if not np.all(np.isfinite(x)):
            k = int(np.flatnonzero(~np.isfinite(x))[0])
            raise ValueError(f"position is not finite at step {k}; nothing was advanced")
        return x, np.diff(np.concatenate(([x0], x))) / dt
    if speed is not None:
        v = np.asarray(speed, dtype=float).reshape(-1)
        if v.size != n_steps:
            raise ValueError(f"speed has {v.size} values for {n_steps} steps")
        if not np.all(np.isfinite(v)):
            k = int(np.flatnonzero(~np.isfinite(v))[0])
            raise ValueError(f"speed is not finite at step {k}; nothing was advanced")
        step = 0.5 * dt * (np.concatenate(([v0], v[:-1])) + v)
        return x0 + np.cumsum(step), v
    if grid is not None:
        start, done, step_length = grid
        x = start + (done + 1 + np.arange(n_steps)) * step_length
        return x, np.full(n_steps, step_length / dt)
    return x0 + (1 + np.arange(n_steps)) * (v0 * dt), np.full(n_steps, v0)


def per_wheel(name: str, value: object, n: int) -> list:
    """``value`` for each of ``n`` wheels: one for all, or a sequence of ``n``."""
    if isinstance(value, (Wheel, Contact, str)) or value is None:
        return [value] * n
    items = list(value)  # type: ignore[call-overload]
    if len(items) != n:
        raise ValueError(f"{name}: {len(items)} given for {n} wheels")
    return items


def kernel_input(a: npt.ArrayLike) -> Real:
    """Return ``a`` as a C-contiguous, writeable float64 array (copied only if need be).

    One numba signature of the N-wheel kernel for every caller: a read-only array
    (a broadcast default, say) is another type to numba, and a second compile of the
    kernel takes seconds.
    """
    a = np.asarray(a, dtype=np.float64)
    return a if a.flags.c_contiguous and a.flags.writeable else np.array(a, order="C")
