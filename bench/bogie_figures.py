"""The figure and numbers of the bogie section of docs/coupling.md.

Run ``python bench/bogie_figures.py [OUTDIR]`` (default docs/coupling): the bogie
preset (two wheels 2.5 m apart) on the default Green matrix (24 m/s, dt 25 us,
memory 0.1 s) from the cache, 0.25 s from the preloaded state, smooth rail and the
0.35 mm x 60 mm dip 2.1 m ahead of the leading wheel (``wheelrail cosim --case flat``).
Writes ``bogie.json`` (the error table of every scheme and step, in-process and over
FMI) and ``fig_bogie_flat.png``.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from wheelrail_ros.fmi.bogie import build_bogie_fmu, cosimulate_bogie_fmi
from wheelrail_ros.fmi.build import build_fmu
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters
from wheelrail_ros.model import vehicle_green as vg
from wheelrail_ros.model.bogie import load_bogie
from wheelrail_ros.model.bogie_coupling import cosimulate_bogie, monolithic_bogie
from wheelrail_ros.model.coupling import STABLE_ERROR
from wheelrail_ros.model.excitation import Indentation
from wheelrail_ros.model.parameters import Wheel

DURATION = 0.25
STEPS = (2.5e-5, 5e-5, 1e-4, 2e-4, 4e-4, 1e-3, 2e-3, 4e-3, 1e-2)
FMI_STEPS = (2.5e-5, 1e-3, 1e-2)
SCHEMES = [(c, o) for c in ("displacement", "wheel") for o in ("jacobi", "gauss-seidel")]


def _row(run, reference) -> dict:  # noqa: ANN001
    err = run.error_against(reference)
    return {"step_s": run.step, "coupling": run.coupling, "order": run.order,
            "bounded": run.stable, "stable": bool(run.stable and err < STABLE_ERROR),
            "error": None if not np.isfinite(err) else err, "diverged_at_s": run.diverged_at_s,
            "reason": run.reason}  # fmt: skip


def main(out: Path) -> None:
    """Compute and save everything."""
    out.mkdir(parents=True, exist_ok=True)
    model = parameters.preset("uic60")
    bogie = load_bogie()
    settings = gm.GreenMatrixSettings()
    green, _ = gm.cached_green_matrix(model.track, settings)
    vehicle, _ = vg.cached_vehicle_green(model.track, settings, bogie.offsets, green=green)
    dip = Indentation(0.35e-3, 0.06, 3.5 * model.track.sleeper.spacing)
    numbers: dict = {"load_average_start": os.getloadavg(), "duration_s": DURATION}
    refs = {}
    for case, exc in (("smooth", None), ("flat", dip)):
        t0 = time.perf_counter()
        ref = refs[case] = monolithic_bogie(vehicle, bogie, DURATION, exc, model.contact)
        numbers[f"{case}_reference"] = {
            "elapsed_s": time.perf_counter() - t0,
            "max_force_N": ref.force.max(axis=0).tolist(),
            "min_force_N": ref.force.min(axis=0).tolist(),
            "time_of_max_s": [float(ref.time[np.argmax(ref.force[:, i])]) for i in range(2)],
            "pitch_range_rad": [float(ref.frame_pitch.min()), float(ref.frame_pitch.max())],
        }
        rows = []
        for coupling, order in SCHEMES:
            for h in STEPS:
                kw = dict(coupling=coupling, order=order, excitation=exc, contact=model.contact)
                run = cosimulate_bogie(vehicle, bogie, DURATION, h, **kw)
                rows.append(_row(run, ref))
                print(case, rows[-1], flush=True)
        numbers[f"{case}_runs"] = rows
    # Over FMI: both FMUs, the flat case, against the in-process runs.
    fmi = []
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        track_fmu = build_fmu(vehicle, Path(tmp) / "WheelRailTrack.fmu",
                              wheel=Wheel(bogie.unsprung_mass, bogie.static_load),
                              contact=model.contact)  # fmt: skip
        vehicle_fmu = build_bogie_fmu(Path(tmp) / "BogieVehicle.fmu", bogie)
        numbers["fmu_build_s"] = time.perf_counter() - t0
        for coupling, order in SCHEMES:
            for h in FMI_STEPS:
                kw = dict(coupling=coupling, order=order, excitation=dip, contact=model.contact)
                a = cosimulate_bogie(vehicle, bogie, DURATION, h, **kw)
                t0 = time.perf_counter()
                b = cosimulate_bogie_fmi(vehicle, bogie, DURATION, h, track_fmu=track_fmu,
                                         vehicle_fmu=vehicle_fmu, **kw)  # fmt: skip
                n = min(a.time.size, b.time.size)
                diff = float(np.abs(a.force[:n] - b.force[:n]).max() / bogie.static_load)
                same = (a.stable, a.diverged_at_s) == (b.stable, b.diverged_at_s)
                fmi.append({**_row(b, refs["flat"]), "elapsed_s": time.perf_counter() - t0,
                            "max_abs_diff_to_in_process_P0": diff, "same_divergence": same})
                print("fmi", fmi[-1], flush=True)
    numbers["flat_fmi_runs"] = fmi
    numbers["load_average_end"] = os.getloadavg()
    (out / "bogie.json").write_text(json.dumps(numbers, indent=1) + "\n")
    _figure(out / "fig_bogie_flat.png", refs["flat"], vehicle, bogie, dip, model.contact)


def _figure(path: Path, ref, vehicle, bogie, dip, contact) -> None:  # noqa: ANN001
    wheel = cosimulate_bogie(vehicle, bogie, DURATION, 1e-3, coupling="wheel", excitation=dip,
                             contact=contact)  # fmt: skip
    disp = cosimulate_bogie(vehicle, bogie, DURATION, 2e-4, coupling="displacement",
                            excitation=dip, contact=contact)  # fmt: skip
    fig = Figure(figsize=(8, 7.5))
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    ms = 1e3
    for i, name in enumerate(("leading wheel 0", "trailing wheel 1 (2.5 m behind)")):
        ax1.plot(ref.time * ms, ref.force[:, i] / 1e3, lw=1.0, label=f"{name}, monolithic")
    ax1.plot(wheel.time * ms, wheel.force[:, 1] / 1e3, "k.", ms=3,
             label="wheel 1, wheel inside, Jacobi, H = 1 ms")  # fmt: skip
    ax1.plot(disp.time * ms, disp.force[:, 0] / 1e3, "r:", lw=1.0,
             label="wheel 0, displacement, Jacobi, H = 0.2 ms")  # fmt: skip
    ax1.set_ylabel("contact force P (kN)")
    ax1.legend(fontsize=7, loc="upper right")
    ax1.set_title("Bogie over a 0.35 mm x 60 mm dip at 24 m/s (down positive)")
    ax2.plot(ref.time * ms, ref.wheel_load / 1e3, lw=1.0)
    ax2.set_ylabel("load on the wheels\nM_u g + F_i (kN)")
    ax2.legend(["wheel 0", "wheel 1"], fontsize=7)
    ax3.plot(ref.time * ms, (ref.sprung_displacement - ref.sprung_displacement[0]) * 1e6,
             label="frame bounce z_b - z_b(0) (um)")  # fmt: skip
    ax3.plot(ref.time * ms, (ref.frame_pitch - ref.frame_pitch[0]) * 1e6,
             label="frame pitch theta - theta(0) (urad, nose down)")  # fmt: skip
    ax3.set_xlabel("time (ms)")
    ax3.legend(fontsize=7)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/coupling"))
