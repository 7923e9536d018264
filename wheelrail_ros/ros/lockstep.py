"""Lockstep with several wheels: per-wheel stamped messages gathered into whole steps.

A master drives track_node by stamped messages, one set per wheel (``wheel_<i>/``
topics, or the plain topics for one wheel). :class:`StepGatherer` decides when the
step to a stamp t is complete (pure Python, no rclpy; docs/ros.md states the rule):

- The *driving* topics of a wheel are ``wheel_displacement`` in displacement
  coupling, ``wheel_position`` and ``static_load_stamped`` in wheel coupling.
  ``lockstep_trigger`` says which of them complete a wheel: ``any`` (the first
  driving message of the wheel stamped t), ``wheel_position``,
  ``static_load_stamped``, or ``both`` (wheel_position *and* static_load_stamped
  stamped t). A driving message that is not a trigger still gives its value to
  the step of its stamp if it arrives before that step is complete.
- The step to t is complete when every wheel is complete for t (all N stamps
  equal, to the nanosecond). It is then advanced to t and every wheel's outputs
  are published stamped t.
- A missing wheel: a pending step is dropped (its stamp is never answered, the
  drop is logged naming the missing wheels and counted as ``incomplete_steps``)
  when a later step completes first (each topic is delivered in order, so the
  missing message can no longer come), or when it has waited more than
  ``lockstep_timeout`` s of wall time, or when more than MAX_PENDING steps wait.
- A trigger message stamped at or before the last completed step is passed on
  alone (a request for the current time re-publishes; an earlier one is
  rejected as going back in time); a non-trigger message stamped so arrives
  after its step and is rejected.
"""

from __future__ import annotations

import dataclasses
import math

MAX_PENDING = 1000
TRIGGERS = ("any", "wheel_position", "static_load_stamped", "both")
KINDS = ("position", "load", "displacement")  # wheel_position, static_load_stamped, ...


def driving_kinds(coupling: str) -> frozenset[str]:
    """Return the kinds of driving message of a wheel in ``coupling``."""
    return frozenset({"displacement"} if coupling == "displacement" else {"position", "load"})


def required_kinds(trigger: str, coupling: str) -> frozenset[str] | None:
    """Return the kinds that complete a wheel (None: any driving one); ValueError if not allowed."""
    if trigger == "any":
        return None
    if coupling == "displacement":
        raise ValueError(
            f"lockstep_trigger = {trigger!r} is for wheel coupling; displacement coupling "
            "is driven by wheel_displacement (lockstep_trigger any)"
        )
    return frozenset({"position", "load"} if trigger == "both" else
                     {"position"} if trigger == "wheel_position" else {"load"})  # fmt: skip


@dataclasses.dataclass
class Step:
    """A step waiting for (or completed by) its wheels' messages."""

    t: float
    since: float  # wall time of its first message, s
    values: list[dict[str, float]]  # per wheel: kind -> value

    def value(self, kind: str) -> list[float]:
        """Per wheel, the value of ``kind`` (NaN where the wheel did not send it)."""
        return [v.get(kind, math.nan) for v in self.values]


@dataclasses.dataclass
class Dropped:
    """A step that will never complete: its stamp and the wheels that did not send."""

    t: float
    missing: list[int]
    reason: str


@dataclasses.dataclass
class Outcome:
    """What one message did: completed a step, must be passed on alone, or was late."""

    step: Step | None = None
    alone: bool = False  # a trigger at or before the last completed step
    late: bool = False  # a non-trigger message after its step
    dropped: list[Dropped] = dataclasses.field(default_factory=list)


class StepGatherer:
    """Gather N wheels' stamped messages into complete steps (module docstring)."""

    def __init__(self, n_wheels: int, coupling: str, trigger: str, timeout: float) -> None:
        self.n = n_wheels
        self.kinds = driving_kinds(coupling)
        self.required = required_kinds(trigger, coupling)
        self.timeout = timeout
        self.pending: dict[int, Step] = {}  # stamp in ns -> step, in arrival order
        self.last_done: int | None = None

    def _complete(self, values: dict[str, float]) -> bool:
        if self.required is None:
            return bool(self.kinds & values.keys())
        return self.required <= values.keys()

    def _is_trigger(self, kind: str) -> bool:
        return self.required is None or kind in self.required

    def add(self, t: float, wheel: int, kind: str, value: float, now: float) -> Outcome:
        """Take wheel ``wheel``'s message of ``kind`` stamped t (s) at wall time ``now``."""
        key = round(t * 1e9)
        if self.last_done is not None and key <= self.last_done:
            return Outcome(alone=self._is_trigger(kind), late=not self._is_trigger(kind))
        step = self.pending.get(key)
        out = Outcome()
        if step is None:
            if len(self.pending) >= MAX_PENDING:
                oldest = next(iter(self.pending))
                out.dropped.append(self._drop(oldest, f"more than {MAX_PENDING} steps wait"))
            step = self.pending[key] = Step(t, now, [{} for _ in range(self.n)])
        step.values[wheel][kind] = value
        if all(self._complete(v) for v in step.values):
            for earlier in [k for k in self.pending if k < key]:
                out.dropped.append(self._drop(earlier, f"the step to t = {t:.9g} s came first"))
            del self.pending[key]
            self.last_done = key
            out.step = step
        return out

    def _drop(self, key: int, reason: str) -> Dropped:
        step = self.pending.pop(key)
        missing = [i for i, v in enumerate(step.values) if not self._complete(v)]
        return Dropped(step.t, missing, reason)

    def expire(self, now: float) -> list[Dropped]:
        """Drop the steps that have waited more than ``timeout`` s (0: wait forever)."""
        if self.timeout <= 0.0:
            return []
        old = [k for k, s in self.pending.items() if now - s.since > self.timeout]
        return [self._drop(k, f"waited more than lockstep_timeout = {self.timeout:g} s")
                for k in old]  # fmt: skip
