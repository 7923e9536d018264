"""track_node's reports: the ``/diagnostics`` status and the INFO status line.

One wheel keeps the keys it always had (``contact_force_n``, ``position_m``, ...);
with several wheels each per-wheel value is keyed ``wheel_<i>/...``
(``wheel_1/contact_force_n``) and the node-level values keep their names.
"""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


def status_line(wheels: Any, real_time_factor: float) -> str:
    """Return the throttled INFO line: simulated time, position and force (each wheel), speed."""
    x, force, contact = wheels.position, wheels.force, wheels.in_contact
    parts = [
        f"{force[i] / 1e3:.2f} kN{'' if contact[i] else ' (contact loss)'}"
        for i in range(wheels.n)
    ]
    return (
        f"t = {wheels.time:.3f} s, x = {x[0]:.2f} m, contact force {', '.join(parts)}, "
        f"real-time factor {real_time_factor:.2f}"
    )


def diagnostics_message(node: Any, wall: float) -> DiagnosticArray:
    """Return the ``/diagnostics`` array of ``node`` (a TrackNode) over the last ``wall`` s."""
    w = node.wheels
    status = DiagnosticStatus()
    status.name = f"wheelrail_ros: {node.get_fully_qualified_name()}"
    status.hardware_id = node.hardware_id
    problem = node._halted or node._last_problem  # noqa: SLF001 - the node's own report
    contact = w.in_contact
    if node._halted:  # noqa: SLF001
        status.level = DiagnosticStatus.ERROR
    elif not contact.all() or problem:
        status.level = DiagnosticStatus.WARN
    else:
        status.level = DiagnosticStatus.OK
    status.message = problem or ("contact" if contact.all() else "contact loss")
    x, force = w.position, w.force
    per_wheel = {
        "position_m": [f"{v:.9g}" for v in x],
        "contact_force_n": [f"{v:.9g}" for v in force],
        "static_load_n": [f"{v:.9g}" for v in node._static_load],  # noqa: SLF001
        "contact_loss": [str(not c).lower() for c in contact],
    }
    values = {"simulated_time_s": f"{w.time:.9g}"}
    for key, items in per_wheel.items():
        if w.n == 1:
            values[key] = items[0]
        else:
            values.update({f"wheel_{i}/{key}": v for i, v in enumerate(items)})
    counts = node._counts  # noqa: SLF001
    sim, cpu = node._sim_advanced, node._cpu  # noqa: SLF001
    values.update({
        "real_time_factor": f"{sim / wall:.4g}" if wall > 0 else "0",
        "compute_real_time_factor": f"{sim / cpu:.4g}" if cpu > 0 else "inf",
        "rejected_inputs": str(counts["rejected"]),
        "beyond_horizon": str(counts["beyond_horizon"]),
        "speed_mismatch": str(counts["speed_mismatch"]),
        "clock_jumps_back": str(counts["clock_jumps_back"]),
        "incomplete_steps": str(counts["incomplete_steps"]),
        "speed_out_of_range": str(counts["speed_out_of_range"]),
        "speed_m_per_s": f"{w.current_speed:g}",
        "dt_s": f"{w.dt:g}",
    })  # fmt: skip
    if w.varying:
        values["speed_range_m_per_s"] = "{:g},{:g}".format(*w.stepper.speed_range)
    if w.defects:
        values["support_defects"] = "; ".join(d.spec() for d in w.defects)
    if w.n > 1:
        values["wheel_offsets_m"] = ",".join(f"{a:g}" for a in w.offsets)
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    msg = DiagnosticArray()
    msg.status = [status]
    return msg
