"""What track_node and vehicle_node share: parameters, ``--help``, the spin loop, shutdown.

- :func:`declare_parameters` declares a node's parameter table with descriptors and
  checks the start-up values first: an integer is accepted for a double, anything
  else out of type or range is one :class:`StartupError` line naming the
  parameter, the value and the allowed range (never rclpy's traceback).
- :func:`run` is a node's ``main``: ``--help`` prints the usage without starting
  ROS; a start-up error is one ``<node>: error: ...`` line and exit status 1;
  SIGINT (a terminal's Ctrl-C reaches the whole process group) and SIGTERM stop
  the loop between callbacks, the node finishes (e.g. writes its file) and the
  process exits 0, without a traceback, however many signals arrive.
"""

from __future__ import annotations

import math
import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

# name: (default, description, read_only, range (lo, hi) or choices or None)
ParameterTable = dict[str, tuple[Any, str, bool, Any]]

# Parameters rclpy or the ROS tooling declares itself.
_BUILTIN = {"use_sim_time", "start_type_description_service"}


class StartupError(RuntimeError):
    """The node cannot start: the reason is in the message (one line)."""


class _Interrupted(BaseException):
    """SIGINT/SIGTERM while the node was starting (e.g. computing its matrix)."""


def _kind(default: Any) -> str:
    if isinstance(default, list):  # [] stands for a list of strings, [0.0] for doubles
        return "double array" if default else "string array"
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, float):
        return "double"
    if isinstance(default, int):
        return "integer"
    return "string"


def _allowed(spec: Any, kind: str) -> str:
    if callable(spec):
        return "a list of doubles" if kind == "double array" else "a list of strings"
    article = "an" if kind == "integer" else "a"
    if isinstance(spec, tuple) and len(spec) == 2 and not isinstance(spec[0], str):
        return f"{article} {kind} in [{spec[0]:g}, {spec[1]:g}]"
    if isinstance(spec, tuple):
        return "one of " + ", ".join(spec)
    return f"{article} {kind}"


def check_value(name: str, value: Any, default: Any, spec: Any) -> Any:
    """Return ``value`` converted to the type of ``default``, or raise StartupError.

    ``spec`` is a numeric range ``(lo, hi)``, a tuple of allowed strings, or None.
    """
    kind = _kind(default)
    if callable(spec):
        try:
            return spec(value)
        except ValueError as exc:
            raise StartupError(f"parameter {name} = {value!r} is not allowed: {exc}") from None
    bad = StartupError(
        f"parameter {name} = {value!r} is not allowed: it must be {_allowed(spec, kind)}"
    )
    if kind == "double":
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad
        value = float(value)  # an integer is a double too: static_load:=100000
        if not math.isfinite(value):
            raise bad
    elif kind == "integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad
    elif kind == "bool":
        if not isinstance(value, bool):
            raise bad
    elif isinstance(value, bool | int | float):
        value = str(value).lower() if isinstance(value, bool) else str(value)
    elif not isinstance(value, str):
        raise bad
    if isinstance(spec, tuple) and len(spec) == 2 and kind in ("double", "integer"):
        if not spec[0] <= value <= spec[1]:
            raise bad
    elif isinstance(spec, tuple) and kind == "string" and value not in spec:
        raise bad
    return value


def declare_parameters(node: Node, table: ParameterTable) -> dict[str, Any]:
    """Declare ``table`` on ``node`` (descriptors with ranges) and return the values.

    The start-up overrides (``-p``, ``--params-file``) are checked by
    :func:`check_value` before rclpy sees them.
    """
    overrides = node._parameter_overrides  # noqa: SLF001 - the only way to vet them first
    for name, (default, _text, _ro, spec) in table.items():
        if name in overrides:
            value = check_value(name, overrides[name].value, default, spec)
            if isinstance(value, list) and not value and default == []:
                # `support_defects: []` (config/track.yaml, a launch): rclpy would type the
                # empty list a byte array and refuse it; the parameter stays unset, i.e. [].
                del overrides[name]
            else:
                overrides[name] = Parameter(name, value=value)
    unknown = sorted(set(overrides) - set(table) - _BUILTIN)
    if unknown:
        node.get_logger().warning(
            f"unknown parameter(s) ignored: {', '.join(unknown)} (see --help)"
        )
    for name, (default, text, read_only, spec) in table.items():
        desc = ParameterDescriptor(name=name, description=text, read_only=read_only)
        kind = _kind(default)
        if kind == "double":
            desc.type = ParameterType.PARAMETER_DOUBLE
            if isinstance(spec, tuple) and len(spec) == 2:
                desc.floating_point_range = [
                    FloatingPointRange(from_value=spec[0], to_value=spec[1], step=0.0)
                ]
        elif kind == "integer":
            desc.type = ParameterType.PARAMETER_INTEGER
            if isinstance(spec, tuple) and len(spec) == 2:
                desc.integer_range = [
                    IntegerRange(from_value=int(spec[0]), to_value=int(spec[1]), step=1)
                ]
        elif kind == "bool":
            desc.type = ParameterType.PARAMETER_BOOL
        elif kind == "double array":
            desc.type = ParameterType.PARAMETER_DOUBLE_ARRAY
        elif kind == "string array":
            desc.type = ParameterType.PARAMETER_STRING_ARRAY
        else:
            desc.type = ParameterType.PARAMETER_STRING
            if isinstance(spec, tuple):
                desc.additional_constraints = "one of " + ", ".join(spec)
        if kind == "string array" and not default:
            # ROS 2 has no typed empty list: declared unset, read as [] (ros2 param
            # describe still gives its type).
            node.declare_parameter(name, Parameter.Type.STRING_ARRAY, desc)
        else:
            node.declare_parameter(name, default, desc)
    values = {}
    for name, (default, *_rest) in table.items():
        try:
            values[name] = node.get_parameter(name).value
        except ParameterUninitializedException:
            values[name] = list(default)
    return values


def usage(name: str, summary: str, table: ParameterTable) -> str:
    """Return the ``--help`` text: how to run the node and every parameter."""
    lines = [
        f"usage: {name} [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] "
        "[-r __ns:=/NAMESPACE] [-r __node:=NAME]]",
        "",
        summary,
        "",
        "parameters (SI units; vertical values in messages are z up, REP 103):",
    ]
    for pname, (default, text, read_only, spec) in table.items():
        extra = ", read-only" if read_only else ""
        lines.append(f"  {pname} ({_kind(default)}, default {default!r}{extra})")
        allowed = "" if callable(spec) else f"; {_allowed(spec, _kind(default))}"
        lines.append(f"      {text}{allowed}")
    return "\n".join(lines)


def _mixed_list(args: list[str]) -> str:
    """Return why a ``-p name:=[...]`` list would be refused by rcl (with a hint), or ''.

    rcl refuses lists that mix integers and doubles, and unquoted strings with a colon
    (``[0.6:voided]``); it would log its own line first, so they are caught here.
    """
    import yaml

    for flag, rule in zip(args, args[1:], strict=False):
        name, sep, text = rule.partition(":=")
        if flag not in ("-p", "--param") or not sep or not text.lstrip().startswith("["):
            continue
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            continue
        if not isinstance(value, list):
            continue
        kinds = {type(v) for v in value}
        if {int, float} <= kinds:
            return (f"parameter {name} = {text} mixes integers and doubles, which ROS 2 "
                    "refuses: write every number as a double, e.g. [0.0, 2.5]")  # fmt: skip
        if any(isinstance(v, str) and ":" in v and f'"{v}"' not in text and f"'{v}'" not in text
               for v in value):  # fmt: skip
            return (f"parameter {name} = {text}: ROS 2 needs each string with a colon "
                    'quoted, e.g. ["0.6:voided"]')  # fmt: skip
    return ""


def _rcl_reason(exc: Exception) -> str:
    """Return the first, readable part of an rcl error (without its C source locations)."""
    text = str(exc).removeprefix("failed to initialize rcl: ")
    text = text.split(", at /")[0].strip()
    if "Sequence should be of same type" in text:
        text += " (write every number of a list as a double, e.g. [0.0, 2.5])"
    return text


def make_executor(kind: str) -> Any:
    """Return an executor: ``events`` (rclpy.experimental.EventsExecutor) or the default."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def run(
    name: str,
    argv: Sequence[str] | None,
    make_node: Callable[[], Any],
    help_text: str,
) -> int:
    """Run a node until it is done or signalled; return the exit status.

    ``make_node()`` returns a node with ``executor_kind`` (str), ``busy()`` (work
    is pending), ``work()`` (do up to ~0.3 s of it), ``done`` (bool) and
    ``finish(interrupted) -> int`` (write results; the exit status).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    own = args[: args.index("--ros-args")] if "--ros-args" in args else args
    if "-h" in own or "--help" in own:
        print(help_text)
        return 0
    stop = {"starting": True, "requested": False}

    def on_signal(signum: int, frame: Any) -> None:  # noqa: ARG001
        if stop["starting"]:
            stop["starting"] = False  # a second signal during the unwinding is ignored
            raise _Interrupted
        stop["requested"] = True

    # Ours for the rest of the process: a late signal must not raise anywhere.
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    mixed = _mixed_list(args)
    if mixed:
        print(f"{name}: error: {mixed}", file=sys.stderr)
        return 1
    node = executor = None
    try:
        try:
            rclpy.init(args=[name, *args], signal_handler_options=SignalHandlerOptions.NO)
        except RCLError as exc:  # e.g. -p a:=[0,2.5]: rcl refuses mixed-type lists
            print(f"{name}: error: {_rcl_reason(exc)}", file=sys.stderr)
            return 1
        try:
            node = make_node()
        except StartupError as exc:
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 1
        except (ValueError, OSError) as exc:  # the model's one-line errors
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 1
        stop["starting"] = False
        executor = make_executor(node.executor_kind)
        executor.add_node(node)
        while not stop["requested"] and not node.done and rclpy.ok():
            executor.spin_once(timeout_sec=0.0 if node.busy() else 0.1)
            node.work()
        return node.finish(stop["requested"])
    except _Interrupted:
        return 0
    finally:
        # Shutting down: every further signal is ignored until the process exits.
        stop["starting"] = False
        stop["requested"] = True
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
