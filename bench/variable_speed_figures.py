"""The braking run of docs/variable_speed.md: its figure and numbers.

``python bench/variable_speed_figures.py``: a wheel (uic60 defaults, preloaded) rolls
0.1 s at 30 m/s, then brakes at 2 m/s^2 to 26 m/s (2 s) over a 60 mm / 12 um
corrugation, through the varying-speed stepper (the default speed rows); the RMS
dynamic force in 0.4 s windows is compared with constant-speed runs at the windows'
mean speeds (the same stepper at one speed, 0.5 s each, the window after the memory).
Writes ``docs/variable_speed/braking.png`` and ``docs/variable_speed/numbers.json``.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import parameters
from wheelrail_ros.model import speed_simulation as ss
from wheelrail_ros.model.speed_profile import SpeedProfile

OUT = Path(__file__).resolve().parent.parent / "docs" / "variable_speed"
LEAD, WINDOW = 0.1, 0.4


def main() -> None:
    """Run, plot, write the numbers."""
    model = parameters.preset("uic60")
    s = gm.GreenMatrixSettings()
    corr = ex.Sine(wavelength=0.06, amplitude=12e-6)
    duration = LEAD + 2.0
    profile = SpeedProfile(np.array([0.0, LEAD, duration]), np.array([30.0, 30.0, 26.0]),
                           "braking 30 -> 26 m/s at 2 m/s^2")  # fmt: skip
    t0 = time.perf_counter()
    rows = ss.speed_rows(model.track, s, (0.0,), (26.0, 30.0))
    run = ss.simulate_speed(rows, model.wheel, model.contact, profile, duration, corr).wheels[0]
    elapsed = time.perf_counter() - t0
    t, p = run.time_s, run.force_n
    edges = LEAD + WINDOW * np.arange(6)
    windows = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = (t > a + 1e-12) & (t <= b + 1e-12)
        v_mean = float(np.mean(run.speed_history_m_s[sel]))
        pw = p[sel]
        const_rows = ss.speed_rows(model.track, s, (0.0,), (v_mean, v_mean))
        flat = SpeedProfile(np.array([0.0, 0.5]), np.array([v_mean, v_mean]), "constant")
        c = ss.simulate_speed(const_rows, model.wheel, model.contact, flat, 0.5, corr).wheels[0]
        pc = c.force_n[c.time_s > s.memory + 1e-12]
        windows.append({
            "window_s": [float(a), float(b)],
            "speed_mean_m_s": v_mean,
            "frequency_hz": v_mean / 0.06,
            "braking_rms_dynamic_n": float(np.std(pw)),
            "constant_rms_dynamic_n": float(np.std(pc)),
            "braking_max_n": float(pw.max()),
            "constant_max_n": float(pc.max()),
        })  # fmt: skip
        w = windows[-1]
        print(f"{a:.1f}-{b:.1f} s, mean {v_mean:.2f} m/s ({w['frequency_hz']:.0f} Hz): RMS "
              f"braking {w['braking_rms_dynamic_n']:.1f} N, constant "
              f"{w['constant_rms_dynamic_n']:.1f} N "
              f"({100 * (w['braking_rms_dynamic_n'] / w['constant_rms_dynamic_n'] - 1):+.2f} %)",
              flush=True)  # fmt: skip
    fig = Figure(figsize=(7.5, 8.0), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(3, 1)
    ax1.plot(t, 1e-3 * p, lw=0.3, color="C3")
    for a in edges:
        ax1.axvline(a, color="0.5", lw=0.8, ls=":")
    ax1.set_xlabel("time, s")
    ax1.set_ylabel("contact force, kN")
    ax1.set_title("braking 30 -> 26 m/s at 2 m/s^2 over a 60 mm / 12 um corrugation", fontsize=9)
    ax1.grid(True, alpha=0.3)
    f_lo, f_hi = 300.0, 700.0
    nfft = 2048
    hop = nfft // 4
    frames = range(0, p.size - nfft, hop)
    spec = np.array([np.abs(np.fft.rfft((p[k : k + nfft] - p[k : k + nfft].mean())
                                        * np.hanning(nfft))) for k in frames])  # fmt: skip
    freq = np.fft.rfftfreq(nfft, s.dt)
    keep = (freq >= f_lo) & (freq <= f_hi)
    tc = (np.array(list(frames)) + nfft / 2) * s.dt
    ax2.pcolormesh(tc, freq[keep], 20 * np.log10(spec[:, keep].T + 1e-9), shading="auto")
    ax2.plot(t, run.speed_history_m_s / 0.06, color="w", lw=0.8, ls="--", label="V / 60 mm")
    ax2.set_xlabel("time, s")
    ax2.set_ylabel("frequency, Hz")
    ax2.legend(loc="upper right", fontsize=8)
    ax2.set_title("force spectrogram (dB), 51 ms frames", fontsize=9)
    v = [w["speed_mean_m_s"] for w in windows]
    ax3.plot(v, [1e-3 * w["constant_rms_dynamic_n"] for w in windows], "o-", color="C0",
             label="constant speed (0.4 s after the memory)")  # fmt: skip
    ax3.plot(v, [1e-3 * w["braking_rms_dynamic_n"] for w in windows], "s", color="C3",
             label="braking, 0.4 s windows")  # fmt: skip
    ax3.set_xlabel("window mean speed, m/s")
    ax3.set_ylabel("RMS dynamic force, kN")
    ax3.legend(fontsize=8)
    ax3.grid(True, alpha=0.3)
    OUT.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT / "braking.png", dpi=110)
    doc = {
        "command": "python bench/variable_speed_figures.py",
        "run_s": elapsed,
        "load_average": list(os.getloadavg()),
        "speed_grid_m_s": [float(x) for x in rows.speeds],
        "weights_mb": rows.nbytes / 1e6,
        "windows": windows,
    }
    (OUT / "numbers.json").write_text(json.dumps(doc, indent=1) + "\n")
    print(f"braking run {elapsed:.1f} s (with the matrices); wrote {OUT}")


if __name__ == "__main__":
    main()
