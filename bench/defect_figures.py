"""The time-domain figures and numbers of docs/defects.md: a wheel over voided sleepers.

Run ``python bench/defect_figures.py [OUTDIR]`` (default docs/defects). At 24 and
60 m/s, with the default Green matrix (dt 25 us, memory 0.1 s, band 2872 Hz, from
the cache), a preloaded wheel rolls from -4.8 m to +4.8 m over the regular track,
one voided sleeper (at 0) and two in a row (at 0 and -0.6 m). Writes run_24.png,
run_60.png and numbers.json (peaks and the run times against the periodic run,
with the load average).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from wheelrail_ros.model import defect_rows, defects, parameters
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import vehicle_green as vg
from wheelrail_ros.model.vehicle_stepper import VehicleStepper

CASES = {
    "regular track": [],
    "one voided sleeper (0 m)": [defects.Defect.voided(0.0)],
    "two in a row (0, -0.6 m)": [defects.Defect.voided(0.0), defects.Defect.voided(-0.6)],
}
START, END = -4.8, 4.8


def run(speed: float, model: parameters.Model) -> dict:
    """Every case at one speed: histories, peaks and timings."""
    settings = gm.GreenMatrixSettings(speed=speed)
    t0 = time.perf_counter()
    green, _ = gm.cached_green_matrix(model.track, settings)
    vehicle = vg.single_wheel(green)
    n = round((END - START) / (speed * settings.dt))
    result = {"matrix_s": time.perf_counter() - t0, "n_steps": n, "cases": {}}
    for name, dfs in CASES.items():
        t0 = time.perf_counter()
        rows = None
        if dfs:
            rows = defect_rows.DefectRows.for_green(vehicle, model.track, dfs)
        setup = time.perf_counter() - t0
        s = VehicleStepper(rows or vehicle, model.wheel, model.contact, start=START,
                           initial="preloaded", laws=rows.laws if rows else ())  # fmt: skip
        t0 = time.perf_counter()
        out = s.advance(n)
        elapsed = time.perf_counter() - t0
        case = {
            "x": out["position"][:, 0], "force": out["force"][:, 0],
            "rail": out["rail_displacement"][:, 0], "setup_s": setup, "run_s": elapsed,
            "load_average": os.getloadavg(),
        }  # fmt: skip
        if rows is not None:
            case["sleepers"] = rows.receivers(out)["sleeper_displacement"]
            case["positions"] = [float(rows.sleeper_positions[j]) for j in rows.sources.sleeper]
            case["data_mb"] = rows.nbytes / 1e6
        result["cases"][name] = case
    return result


def plot(speed: float, result: dict, path: Path) -> None:
    fig = Figure(figsize=(7.5, 8.0), layout="constrained")
    ax_p, ax_w, ax_z = fig.subplots(3, 1, sharex=True)
    for (name, case), color in zip(result["cases"].items(), ("0.3", "C3", "C0"), strict=True):
        x = case["x"]
        ax_p.plot(x, 1e-3 * case["force"], color=color, lw=0.9, label=name)
        ax_w.plot(x, 1e3 * case["rail"], color=color, lw=0.9, label=name)
        if "sleepers" in case:
            for k, xs in enumerate(case["positions"]):
                ax_z.plot(x, 1e3 * case["sleepers"][:, k], color=color, lw=0.9,
                          ls="-" if xs == 0.0 else "--",
                          label=f"{name}: sleeper at {xs:g} m")  # fmt: skip
    ax_p.set_ylabel("contact force, kN")
    ax_w.set_ylabel("rail under the wheel, mm")
    ax_z.set_ylabel("voided sleeper, mm")
    ax_z.set_xlabel("wheel position, m (voided sleeper at 0)")
    for ax in (ax_w, ax_z):
        ax.invert_yaxis()  # downward positive, drawn downward
    for ax in (ax_p, ax_w, ax_z):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    fig.suptitle(f"uic60, {speed:g} m/s, dt 25 us, memory 0.1 s, 2872 Hz, preloaded", fontsize=10)
    fig.savefig(path, dpi=110)


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    model = parameters.preset("uic60")
    numbers: dict = {}
    for speed in (24.0, 60.0):
        result = run(speed, model)
        plot(speed, result, out / f"run_{speed:g}.png")
        base = result["cases"]["regular track"]
        numbers[f"{speed:g}"] = {
            "n_steps": result["n_steps"],
            "cases": {
                name: {
                    "force_max_n": float(c["force"].max()),
                    "force_min_n": float(c["force"].min()),
                    "rail_max_m": float(c["rail"].max()),
                    "sleeper_max_m": (None if "sleepers" not in c
                                      else float(np.nanmax(c["sleepers"]))),
                    "setup_s": c["setup_s"],
                    "run_s": c["run_s"],
                    "run_vs_periodic": c["run_s"] / base["run_s"],
                    "load_average": c["load_average"],
                    "defect_data_mb": c.get("data_mb"),
                }  # fmt: skip
                for name, c in result["cases"].items()
            },
        }
        print(json.dumps(numbers[f"{speed:g}"], indent=1), flush=True)
    (out / "numbers.json").write_text(json.dumps(numbers, indent=1) + "\n")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/defects"))
