"""The figure and numbers of the braking section of docs/coupling.md (issue 20).

Run ``python bench/braking_figures.py [OUTDIR]`` (default docs/coupling): the quarter
vehicle braking at 1.5 m/s^2 from 30 m/s for 2 s over a 60 mm / 12 um corrugation,
on the default step settings (dt 25 us, memory 0.1 s, band 2872 Hz) with the speed
rows of 27-30 m/s from the cache. The monolithic reference and co-simulations in
process, and over FMI (QuarterVehicle.fmu on the one-wheel WheelRailTrack.fmu with its
``speed`` input) when the track FMU has one. Writes ``braking.json`` and
``fig_braking_spectrogram.png`` (the contact force's spectrogram, from the FMI run when
there is one, else from the reference).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.signal
from matplotlib.figure import Figure

from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters
from wheelrail_ros.model import speed_simulation as ss
from wheelrail_ros.model.braking import cosimulate_braking, monolithic_braking
from wheelrail_ros.model.coupling import STABLE_ERROR
from wheelrail_ros.model.excitation import Sine
from wheelrail_ros.model.speed_profile import SpeedProfile
from wheelrail_ros.model.vehicle import QuarterVehicle

V0, A, DURATION = 30.0, -1.5, 2.0
WAVELENGTH, AMPLITUDE = 0.06, 12e-6
RUNS = [("wheel", "jacobi", h) for h in (1e-4, 1e-3, 1e-2)] + [
    ("wheel", "gauss-seidel", h) for h in (1e-4, 1e-3, 1e-2)
] + [("displacement", "gauss-seidel", h) for h in (2.5e-5, 1e-4, 1e-3)]
FMI_RUNS = [("wheel", "jacobi", 1e-3), ("wheel", "gauss-seidel", 1e-4),
            ("displacement", "gauss-seidel", 1e-4)]  # fmt: skip


def _row(run, reference) -> dict:  # noqa: ANN001
    err = run.error_against(reference)
    return {"step_s": run.step, "coupling": run.coupling, "order": run.order,
            "stable": bool(run.stable and err < STABLE_ERROR),
            "error": None if not np.isfinite(err) else err, "reason": run.reason}  # fmt: skip


def _track_fmu(rows, model, vehicle, tmp: Path):  # noqa: ANN001, ANN202
    """Build the one-wheel track FMU for the speed range, or None if it has no speed input."""
    from fmpy import read_model_description

    from wheelrail_ros.fmi.build import build_fmu
    from wheelrail_ros.model.parameters import Wheel

    try:
        path = build_fmu(rows, tmp / "WheelRailTrack.fmu",
                         wheel=Wheel(vehicle.unsprung_mass, vehicle.static_load),
                         contact=model.contact, initial_speed=V0, precision="mixed")  # fmt: skip
    except (TypeError, ValueError, AttributeError) as exc:
        print("no track FMU for a speed range:", exc)
        return None
    md = read_model_description(str(path))
    if not any(v.name == "speed" and v.causality == "input" for v in md.modelVariables):
        print("the track FMU has no speed input")
        return None
    return path


def main(out: Path) -> None:
    """Compute and save everything."""
    out.mkdir(parents=True, exist_ok=True)
    model = parameters.preset("uic60")
    vehicle = QuarterVehicle()
    settings = gm.GreenMatrixSettings()
    profile = SpeedProfile.constant_acceleration(V0, A, DURATION)
    numbers: dict = {"load_average_start": os.getloadavg(), "speed_m_s": [V0, V0 + A * DURATION],
                     "acceleration_m_s2": A, "duration_s": DURATION,
                     "corrugation": [WAVELENGTH, AMPLITUDE]}  # fmt: skip
    t0 = time.perf_counter()
    rows = ss.speed_rows(model.track, settings, (0.0,), profile.range(DURATION), weights="mixed")
    numbers["rows_s"] = time.perf_counter() - t0
    corrugation = Sine(wavelength=WAVELENGTH, amplitude=AMPLITUDE)
    kw = dict(speed=profile, excitation=corrugation, contact=model.contact)
    t0 = time.perf_counter()
    ref = monolithic_braking(rows, vehicle, DURATION, **kw)
    numbers["reference"] = {"elapsed_s": time.perf_counter() - t0, "stable": ref.stable,
                            "max_force_N": float(ref.force.max()),
                            "min_force_N": float(ref.force.min())}  # fmt: skip
    print(numbers, flush=True)
    rows_out = []
    for coupling, order, h in RUNS:
        t0 = time.perf_counter()
        run = cosimulate_braking(rows, vehicle, DURATION, h, coupling=coupling, order=order, **kw)
        rows_out.append({**_row(run, ref), "elapsed_s": time.perf_counter() - t0})
        print(rows_out[-1], flush=True)
    numbers["runs"] = rows_out
    shown, label = ref, "monolithic reference (in process)"
    with tempfile.TemporaryDirectory() as tmp:
        track_fmu = _track_fmu(rows, model, vehicle, Path(tmp))
        fmi = []
        if track_fmu is not None:
            from wheelrail_ros.fmi.braking import cosimulate_braking_fmi, sampled_profile

            x_end = float(profile.distance(DURATION)) + 1.0
            samples = sampled_profile(corrugation, -1.0, x_end, spacing=2.5e-4)
            pkw = dict(speed=profile, excitation=samples, contact=model.contact)
            pref = monolithic_braking(rows, vehicle, DURATION, **pkw)
            numbers["profile_reference_vs_exact_P0"] = float(
                np.abs(pref.force - ref.force).max() / vehicle.static_load
            )
            for coupling, order, h in FMI_RUNS:
                a = cosimulate_braking(rows, vehicle, DURATION, h, coupling=coupling,
                                       order=order, start_at_rest=True, **pkw)  # fmt: skip
                t0 = time.perf_counter()
                b = cosimulate_braking_fmi(rows, vehicle, DURATION, h, track_fmu=track_fmu,
                                           coupling=coupling, order=order, profile=samples,
                                           speed=profile, contact=model.contact)  # fmt: skip
                n = min(a.time.size, b.time.size)
                fmi.append({**_row(b, pref), "elapsed_s": time.perf_counter() - t0,
                            "max_abs_diff_to_in_process_P0":
                                float(np.abs(a.force[:n] - b.force[:n]).max()
                                      / vehicle.static_load)})  # fmt: skip
                print("fmi", fmi[-1], flush=True)
                if (coupling, order, h) == ("wheel", "jacobi", 1e-3):
                    shown, label = b, "over FMI, wheel inside, Jacobi, H = 1 ms"
        numbers["fmi_runs"] = fmi
    numbers["load_average_end"] = os.getloadavg()
    numbers["figure"] = label
    _figure(out / "fig_braking_spectrogram.png", shown, label, profile, model, numbers)
    (out / "braking.json").write_text(json.dumps(numbers, indent=1) + "\n")


def _figure(path: Path, run, label: str, profile, model, numbers: dict) -> None:  # noqa: ANN001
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
    ax1.set_title(f"Quarter vehicle braking {V0:g} -> {V0 + A * DURATION:g} m/s at "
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
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/coupling"))
