"""Lockstep in batches: several steps per message, one answer per batch (std_msgs only).

One request per step costs a round trip each (about 0.6 ms here whatever the node
does), which caps a lockstep master near 1.7x real time at dt = 25 us. A master that
knows its input several steps ahead (a prescribed motion, a Jacobi scheme over a macro
step, a replay) sends them in one message and gets every step's outputs in one answer.

``lockstep_batch`` (std_msgs/Float64MultiArray, in): K rows of ``1 + N`` columns,
row-major: ``t_k`` (s, simulated time, increasing, after the simulated time) then one
value per wheel: the wheel displacement (m, z up) in displacement coupling, the load on
the wheel P0 (N, >= 0) in wheel coupling. ``layout.dim`` may describe it (K, 1 + N);
else the rows are ``len(data) / (1 + N)``. The node advances to each t_k in turn, the
input ramping linearly from the previous row's value, as K lockstep requests would.

``contact_force_batch`` (Float64MultiArray, out): K rows of ``1 + 3 N`` columns: ``t_k``
then per wheel the contact force P (N), the rail displacement and the wheel displacement
(m, z up) at t_k. The per-wheel topics publish the state at the last t_K (with the
wheel's velocity) as a single request would.

The K rows are advanced as one job (one stepper call per chunk, not one per row), the
input through the rows piecewise linearly from the value held before the batch.
"""

from __future__ import annotations

import math

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from . import conversions as conv

MAX_ROWS = 100_000
OUT_FIELDS = ("contact_force", "rail_displacement", "wheel_displacement")


class BatchError(ValueError):
    """A batch request that cannot be run: the reason (one line)."""


def parse_request(msg: Float64MultiArray, n_wheels: int, coupling: str) -> np.ndarray:
    """Return the rows (K, 1 + N) of a request, values converted to the model's signs."""
    cols = 1 + n_wheels
    data = np.asarray(msg.data, dtype=float)
    dims = list(msg.layout.dim)
    if dims and (len(dims) != 2 or dims[1].size != cols or dims[0].size * cols != data.size):
        raise BatchError(
            f"lockstep_batch layout {[d.size for d in dims]} does not describe rows of "
            f"1 + {n_wheels} columns (t, one value per wheel) holding {data.size} values"
        )
    if data.size == 0 or data.size % cols:
        raise BatchError(
            f"lockstep_batch has {data.size} values: not whole rows of 1 + {n_wheels} "
            "columns (t, one value per wheel)"
        )
    rows = data.reshape(-1, cols).copy()
    if rows.shape[0] > MAX_ROWS:
        raise BatchError(f"lockstep_batch has {rows.shape[0]} rows; at most {MAX_ROWS}")
    if not np.all(np.isfinite(rows)):
        raise BatchError("lockstep_batch holds a value that is not finite")
    if np.any(np.diff(rows[:, 0]) <= 0.0):
        raise BatchError("lockstep_batch times must increase from row to row")
    if coupling == "displacement":
        rows[:, 1:] = conv.down_from_z_up(rows[:, 1:])
    elif np.any(rows[:, 1:] < 0.0):
        raise BatchError("lockstep_batch loads must be >= 0 N (the load on each wheel)")
    return rows


def answer(rows: list[list[float]], n_wheels: int) -> Float64MultiArray:
    """Return the ``contact_force_batch`` message of the collected rows."""
    msg = Float64MultiArray()
    cols = 1 + len(OUT_FIELDS) * n_wheels
    msg.layout.dim = [
        MultiArrayDimension(label="steps", size=len(rows), stride=len(rows) * cols),
        MultiArrayDimension(label="t," + ",".join(
            f"{f}_{i}" for i in range(n_wheels) for f in OUT_FIELDS), size=cols, stride=cols),
    ]  # fmt: skip
    msg.data = [float(v) for row in rows for v in row]
    return msg


class Batch:
    """The rows of one request as one job: the per-step inputs and the answer's rows."""

    def __init__(self, rows: np.ndarray, steps: np.ndarray) -> None:
        self.rows = rows  # (K, 1 + N): t, the driven value per wheel (model signs)
        self.steps = steps  # steps from the job's start to each row, increasing
        self.out: list[list[float]] = []

    def inputs(self, held: np.ndarray, done: int, m: int) -> np.ndarray:
        """Return the driven input at the job's steps done+1 .. done+m, (m, N), row to row."""
        j = done + 1.0 + np.arange(m)
        xp = np.concatenate([[0.0], self.steps.astype(float)])
        return np.column_stack([
            np.interp(j, xp, np.concatenate([[held[i]], self.rows[:, 1 + i]]))
            for i in range(held.size)
        ])  # fmt: skip

    def collect(self, out: dict[str, np.ndarray], done: int, m: int) -> None:
        """Keep the answer rows of the rows whose step lies in this chunk."""
        for k in np.flatnonzero((self.steps > done) & (self.steps <= done + m)):
            r = int(self.steps[k]) - done - 1
            row = [float(self.rows[k, 0])]
            for i in range(out["force"].shape[1]):
                row += [float(out["force"][r, i]), -float(out["rail_displacement"][r, i]),
                        -float(out["wheel_displacement"][r, i])]  # fmt: skip
            self.out.append([v if math.isfinite(v) else math.nan for v in row])
