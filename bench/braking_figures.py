"""The figure and numbers of the braking section of docs/coupling.md (issue 20).

Run ``python bench/braking_figures.py [OUTDIR] [--duration S]`` (default docs/coupling,
2 s): the quarter vehicle braking at 1.5 m/s^2 from 30 m/s over a 60 mm / 12 um
corrugation, on the default step settings (dt 25 us, memory 0.1 s, band 2872 Hz) with
the speed rows of the run's speed range from the cache (weights "mixed", which the track
FMU mirrors). Every run sees the same corrugation, sampled every 0.25 mm into one profile
(the track FMU's ``profile_file``). First the monolithic reference (in process), then
over FMI (``QuarterVehicle.fmu`` on the one-wheel ``WheelRailTrack.fmu`` with its
``speed`` input, fmpy) each FMI run beside the same run in process, then the rest of the
in-process sweep. Writes ``braking.json`` (after every run) and
``fig_braking_spectrogram.png``: the contact force's spectrogram of the FMI run, wheel
inside, Gauss-Seidel, H = 0.1 ms. ``--figure``: that FMI run and the figure only;
``--libcosim``: the same case in OSP libcosim (wheel inside, Jacobi, 1 ms) against the
in-process run, into ``braking_libcosim.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.signal
from matplotlib.figure import Figure

from wheelrail_ros.fmi.braking import (
    braking_in_libcosim,
    cosimulate_braking_fmi,
    sampled_profile,
    write_profile_csv,
)
from wheelrail_ros.fmi.build import build_fmu
from wheelrail_ros.fmi.master import build_vehicle_fmu
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters
from wheelrail_ros.model import speed_simulation as ss
from wheelrail_ros.model.braking import cosimulate_braking, monolithic_braking
from wheelrail_ros.model.coupling import STABLE_ERROR
from wheelrail_ros.model.excitation import Sine
from wheelrail_ros.model.parameters import Wheel
from wheelrail_ros.model.speed_profile import SpeedProfile
from wheelrail_ros.model.vehicle import QuarterVehicle

V0, A = 30.0, -1.5
WAVELENGTH, AMPLITUDE = 0.06, 12e-6
SPACING = 2.5e-4  # m, the profile's sampling
WEIGHTS = "mixed"
FMI_RUNS = [("wheel", "jacobi", 1e-3), ("wheel", "gauss-seidel", 1e-4),
            ("displacement", "gauss-seidel", 1e-4)]  # fmt: skip
SHOWN = ("wheel", "gauss-seidel", 1e-4)  # sampled at 10 kHz: the lines to 1.2 kHz
SHOWN_LABEL = "over FMI (fmpy), wheel inside, Gauss-Seidel, H = 0.1 ms"
RUNS = [("wheel", "jacobi", h) for h in (1e-4, 1e-3, 1e-2)] + [
    ("wheel", "gauss-seidel", h) for h in (1e-4, 1e-3, 1e-2)
] + [("displacement", "gauss-seidel", h) for h in (2.5e-5, 1e-4, 1e-3)]


def _row(run, reference) -> dict:  # noqa: ANN001
    err = run.error_against(reference)
    return {"step_s": run.step, "coupling": run.coupling, "order": run.order,
            "stable": bool(run.stable and err < STABLE_ERROR),
            "error": None if not np.isfinite(err) else err, "reason": run.reason}  # fmt: skip


def _diff(a, b, p0: float) -> dict:  # noqa: ANN001
    """Max differences of two runs over their common communication points."""
    n = min(a.time.size, b.time.size)

    def most(name: str) -> float:
        return float(np.abs(getattr(a, name)[:n] - getattr(b, name)[:n]).max())

    return {"points": n, "same_length": a.time.size == b.time.size,
            "max_abs_force_diff_P0": most("force") / p0,
            "max_abs_wheel_displacement_diff_m": most("wheel_displacement"),
            "max_abs_sprung_displacement_diff_m": most("sprung_displacement")}


def _setup(duration: float):  # noqa: ANN202
    """The case: model, vehicle, speed profile, the speed rows and the sampled corrugation."""
    model = parameters.preset("uic60")
    profile = SpeedProfile.constant_acceleration(V0, A, duration)
    t0 = time.perf_counter()
    rows = ss.speed_rows(model.track, gm.GreenMatrixSettings(), (0.0,), profile.range(duration),
                         weights=WEIGHTS)  # fmt: skip
    rows_s = time.perf_counter() - t0
    x_end = float(profile.distance(duration)) + 1.0
    samples = sampled_profile(Sine(wavelength=WAVELENGTH, amplitude=AMPLITUDE), -1.0, x_end,
                              spacing=SPACING)  # fmt: skip
    numbers = {"load_average_start": os.getloadavg(), "speed_m_s": [V0, V0 + A * duration],
               "acceleration_m_s2": A, "duration_s": duration,
               "corrugation": [WAVELENGTH, AMPLITUDE], "profile_spacing_m": SPACING,
               "weights": WEIGHTS, "rows_s": rows_s}  # fmt: skip
    return model, QuarterVehicle(), profile, rows, samples, numbers


def _build(rows, model, vehicle, tmp: Path):  # noqa: ANN001, ANN202
    """The one-wheel track FMU for the speed range and the quarter vehicle FMU."""
    track_fmu = build_fmu(rows, tmp / "WheelRailTrack.fmu",
                          wheel=Wheel(vehicle.unsprung_mass, vehicle.static_load),
                          contact=model.contact, initial_speed=V0, precision=WEIGHTS)  # fmt: skip
    return track_fmu, build_vehicle_fmu(tmp / "QuarterVehicle.fmu", vehicle)


def main(out: Path, duration: float) -> None:
    """Compute and save everything."""
    out.mkdir(parents=True, exist_ok=True)
    model, vehicle, profile, rows, samples, numbers = _setup(duration)
    p0 = vehicle.static_load

    def save() -> None:
        numbers["load_average_now"] = os.getloadavg()
        (out / "braking.json").write_text(json.dumps(numbers, indent=1) + "\n")

    kw = dict(speed=profile, excitation=samples, contact=model.contact)
    t0 = time.perf_counter()
    ref = monolithic_braking(rows, vehicle, duration, **kw)
    numbers["reference"] = {"elapsed_s": time.perf_counter() - t0, "stable": ref.stable,
                            "max_force_N": float(ref.force.max()),
                            "min_force_N": float(ref.force.min())}  # fmt: skip
    save()
    print(numbers, flush=True)
    done: dict = {}
    fmi: list = []
    numbers["fmi_runs"] = fmi
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        track_fmu, vehicle_fmu = _build(rows, model, vehicle, Path(tmp))
        numbers["fmu_build_s"] = time.perf_counter() - t0
        numbers["track_fmu_bytes"] = os.path.getsize(track_fmu)
        for coupling, order, h in FMI_RUNS:
            t0 = time.perf_counter()
            a = cosimulate_braking(rows, vehicle, duration, h, coupling=coupling, order=order,
                                   start_at_rest=True, **kw)  # fmt: skip
            done[coupling, order, h] = {**_row(a, ref), "elapsed_s": time.perf_counter() - t0}
            t0 = time.perf_counter()
            b = cosimulate_braking_fmi(rows, vehicle, duration, h, track_fmu=track_fmu,
                                       vehicle_fmu=vehicle_fmu, coupling=coupling,
                                       order=order, profile=samples, speed=profile,
                                       contact=model.contact)  # fmt: skip
            fmi.append({**_row(b, ref), "elapsed_s": time.perf_counter() - t0,
                        "fmi_vs_in_process": _diff(a, b, p0)})  # fmt: skip
            print("fmi", fmi[-1], flush=True)
            if (coupling, order, h) == SHOWN:
                numbers["figure"] = SHOWN_LABEL
                _figure(out / "fig_braking_spectrogram.png", b, SHOWN_LABEL, profile, model,
                        duration)  # fmt: skip
            save()
    runs = []
    numbers["runs"] = runs
    for coupling, order, h in RUNS:
        if (coupling, order, h) not in done:
            t0 = time.perf_counter()
            run = cosimulate_braking(rows, vehicle, duration, h, coupling=coupling,
                                     order=order, start_at_rest=True, **kw)  # fmt: skip
            done[coupling, order, h] = {**_row(run, ref), "elapsed_s": time.perf_counter() - t0}
        runs.append(done[coupling, order, h])
        print(runs[-1], flush=True)
        save()
    numbers["load_average_end"] = os.getloadavg()
    save()


def libcosim(out: Path, duration: float, step: float = 1e-3) -> None:
    """The same case in OSP libcosim (wheel inside, Jacobi) against the in-process run."""
    out.mkdir(parents=True, exist_ok=True)
    model, vehicle, profile, rows, samples, numbers = _setup(duration)
    a = cosimulate_braking(rows, vehicle, duration, step, speed=profile, excitation=samples,
                           contact=model.contact, coupling="wheel", order="jacobi",
                           start_at_rest=True)  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        track_fmu, vehicle_fmu = _build(rows, model, vehicle, Path(tmp))
        csv = Path(tmp) / "profile.csv"
        write_profile_csv(csv, samples)
        t0 = time.perf_counter()
        b = braking_in_libcosim(track_fmu, vehicle_fmu, profile, duration, step,
                                initial_displacement=float(a.wheel_displacement[0, 0]),
                                profile_file=csv)  # fmt: skip
        numbers["libcosim_elapsed_s"] = time.perf_counter() - t0
    p0 = vehicle.static_load
    force_diff = np.abs(b["force"] - a.force[1:, 0]).max() / p0
    sprung_diff = np.abs(b["sprung_displacement"] - a.sprung_displacement[1:]).max()
    numbers.update({"step_s": step, "points": int(b["time"].size),
                    "max_abs_force_diff_to_in_process_P0": float(force_diff),
                    "max_abs_sprung_diff_m": float(sprung_diff),
                    "position_drift_end_m": float(b["position"][-1] - profile.distance(duration)),
                    "load_average_end": os.getloadavg()})  # fmt: skip
    (out / "braking_libcosim.json").write_text(json.dumps(numbers, indent=1) + "\n")
    print(numbers)


def figure(out: Path, duration: float) -> None:
    """Only the figure: the FMI run SHOWN (its label goes into braking.json if there)."""
    model, vehicle, profile, rows, samples, _ = _setup(duration)
    coupling, order, h = SHOWN
    with tempfile.TemporaryDirectory() as tmp:
        track_fmu, vehicle_fmu = _build(rows, model, vehicle, Path(tmp))
        b = cosimulate_braking_fmi(rows, vehicle, duration, h, track_fmu=track_fmu,
                                   vehicle_fmu=vehicle_fmu, coupling=coupling, order=order,
                                   profile=samples, speed=profile,
                                   contact=model.contact)  # fmt: skip
    _figure(out / "fig_braking_spectrogram.png", b, SHOWN_LABEL, profile, model, duration)
    path = out / "braking.json"
    if path.exists():
        numbers = json.loads(path.read_text())
        numbers["figure"] = SHOWN_LABEL
        path.write_text(json.dumps(numbers, indent=1) + "\n")


def _figure(path: Path, run, label: str, profile, model, duration: float) -> None:  # noqa: ANN001
    t, p = run.time, run.force[:, 0]
    fs = 1.0 / (t[1] - t[0])
    nper = int(round(0.1 * fs))
    f, tt, sxx = scipy.signal.spectrogram(p - p.mean(), fs=fs, nperseg=nper,
                                          noverlap=nper * 3 // 4, scaling="spectrum")  # fmt: skip
    amp = np.sqrt(2.0 * sxx) / 1e3  # kN, amplitude of a sine in the window
    fig = Figure(figsize=(8, 6.5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=(1, 2))
    ax1.plot(t, p / 1e3, lw=0.3)
    ax1.set_ylabel("contact force P (kN)")
    ax1.set_title(f"Quarter vehicle braking {V0:g} -> {V0 + A * duration:g} m/s at "
                  f"{-A:g} m/s^2 over a {WAVELENGTH * 1e3:g} mm / {AMPLITUDE * 1e6:g} um "
                  f"corrugation\n({label})", fontsize=9)  # fmt: skip
    band = f <= 1200.0
    mesh = ax2.pcolormesh(tt, f[band], 20 * np.log10(np.maximum(amp[band], 1e-6)),
                          shading="auto", vmin=-40, vmax=20)  # fmt: skip
    v = profile.speed(tt)
    ax2.plot(tt, v / WAVELENGTH, "w--", lw=0.8, label="V(t) / 60 mm (corrugation)")
    ax2.plot(tt, v / model.track.sleeper.spacing, "w:", lw=0.8,
             label="V(t) / d (sleeper passing)")  # fmt: skip
    ax2.set_ylabel("frequency (Hz)")
    ax2.set_xlabel("time (s)")
    ax2.legend(fontsize=7, loc="upper right")
    fig.colorbar(mesh, ax=ax2, label="amplitude, dB re 1 kN (0.1 s windows)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", type=Path, default=Path("docs/coupling"))
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--libcosim", action="store_true",
                        help="only the run in OSP libcosim (braking_libcosim.json)")
    parser.add_argument("--figure", action="store_true", help="only the figure")
    cli = parser.parse_args()
    (libcosim if cli.libcosim else figure if cli.figure else main)(cli.out, cli.duration)
