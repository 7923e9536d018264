"""All the performance figures of issue 15 in one run, as one table (not a test).

Measured here, each against its target, with the load average before and after
(the machine is shared: figures vary with it):

* default Green matrix (UIC60, 24 m/s, 25 us, 0.1 s, 2872 Hz, 16 nodes), cold:
  ``compute_green_matrix`` (the Green-function table path) and, unless
  ``--no-legacy``, the previous path (bench/legacy_green_matrix.py) in the same run;
  wall and CPU time, and the stages of the new path;
* a new speed (30 m/s) and a new dt (20 us) on a track whose table is cached;
* peak RSS of ``wheelrail precompute`` in a child process;
* warm ``wheelrail simulate --duration 0.5``, whole process, best of 3, with the
  numba JIT kernel (the path before) and with the kernel compiled ahead of time
  (``wheelrail precompute --kernel``), and the start-up of python, numpy, numba alone;
* stepping one wheel (``Stepper.advance``, 1 s simulated, preloaded): exact
  weights (the path before), "shaped16" and float32 from lag 1, wall and CPU
  real-time factors, the force error against the exact weights over a 12 um /
  60 mm corrugation and over a 1.5 mm x 120 mm flat (contact lost), the bytes a
  step reads, and the fixed cost per step (an 8-lag matrix);
* two wheels 2.5 m apart (``VehicleStepper``), exact and "shaped16" weights, the
  bytes a step reads and the cost that is not history (8-lag matrices);
* one wheel braking 30 -> 26 m/s through the speed rows (issue 20), both representations;
* ``wheelrail report`` (only with ``--report``: minutes): wall time and peak RSS.

Child processes run with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset (they may
slow OpenBLAS on this machine); this process leaves its own environment alone.

Run against the installed package (``./scripts/test.sh`` installs it)::

    .venv/bin/python bench/run_all.py [--no-legacy] [--report]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import green_matrix as gm
from wheelrail_ros.model import green_table as gt
from wheelrail_ros.model import parameters, stepper

ROWS: list[tuple[str, str, str, str]] = []


def _row(what: str, target: str, measured: str, note: str = "") -> None:
    ROWS.append((what, target, measured, note))
    print(f"  {what}: {measured}  {note}", flush=True)


def _timed(fn):  # noqa: ANN001, ANN202
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - wall, time.process_time() - cpu, out


def _child_env(cache: Path) -> dict[str, str]:
    drop = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env["WHEELRAIL_CACHE_DIR"] = str(cache)
    return env


def _child(cmd: list[str], env: dict[str, str]) -> tuple[float, float, float]:
    """Run cmd; return (wall s, CPU s, peak RSS MB) of the child."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, after.ru_maxrss / 1024.0  # max over children so far (kB on Linux)


def _miss(value: float, target: float, sense: str) -> str:
    """'target met', or by how much it is missed."""
    ok = value <= target if sense == "le" else value >= target
    if ok:
        return "target met"
    factor = value / target if sense == "le" else target / value
    return f"target missed by {factor:.2f}x"


def _step_seconds(st, zr, repeats: int = 5) -> tuple[float, float]:  # noqa: ANN001
    """Best wall and CPU seconds of ``st.advance(roughness=zr)`` from a reset."""
    st.advance(10)
    wall = cpu = float("inf")
    for _ in range(repeats):
        st.reset()
        w0, c0 = time.perf_counter(), time.process_time()
        st.advance(roughness=zr)
        cpu = min(cpu, time.process_time() - c0)
        wall = min(wall, time.perf_counter() - w0)
    return wall, cpu


def _bogie_rows(track, s) -> None:  # noqa: ANN001
    """Two wheels 2.5 m apart through VehicleStepper: each representation, bytes, fixed cost."""
    from wheelrail_ros.model import parameters as prm
    from wheelrail_ros.model import vehicle_green as vg
    from wheelrail_ros.model import vehicle_stepper as vs

    model = prm.preset("uic60")
    n = 8000

    def seconds(green, **kw):  # noqa: ANN001, ANN003, ANN202
        st = vs.VehicleStepper(green, model.wheel, model.contact, initial="preloaded", **kw)
        st.advance(10)
        wall = cpu = float("inf")
        for _ in range(3):
            st.reset()
            w0, c0 = time.perf_counter(), time.process_time()
            st.advance(n)
            cpu = min(cpu, time.process_time() - c0)
            wall = min(wall, time.perf_counter() - w0)
        return wall, cpu, st

    short = dataclasses.replace(s, memory=7 * s.dt)  # 8 lags: the cost that is not history
    fixed = seconds(vg.cached_vehicle_green(track, short, (0.0, 2.5))[0])[1] / n
    bogie, _ = vg.cached_vehicle_green(track, s, (0.0, 2.5))
    for label, kw in (("exact weights (the path before)", {"weights": "exact"}),
                      ("weights 'shaped16'", {"weights": "shaped16"}),
                      ("weights 'decimated' (the default)", {"weights": "decimated"})):  # fmt: skip
        wall, cpu, st = seconds(bogie, **kw)
        rows = st.rows.weights
        nbytes = sum(rows.row_bytes(q * bogie.shape[0]) for q in range(len(bogie.matrices)))
        rate = nbytes / max(cpu / n - fixed, 1e-12) / 1e9
        rt = n * s.dt / cpu
        _row(f"two wheels, {label}", ">= 8x",
             f"{n * s.dt / wall:.1f}x real time wall, {rt:.1f}x CPU",
             f"CPU: {_miss(rt, 8.0, 'ge')}; {nbytes / 1024:.1f} KiB of weights per step from "
             f"{rows.nbytes / 1e6:.0f} MB (4 matrices), {rate:.1f} GB/s; fixed cost "
             f"{fixed * 1e6:.2f} us per step (8-lag matrices, exact: the sums' calls, the "
             f"coupled solve, the state); 8x needs "
             f"{s.dt / 8.0 * 1e6:.2f} us per step")  # fmt: skip


def _speed_rows(track, s) -> None:  # noqa: ANN001
    """One wheel braking 30 -> 26 m/s at 2 m/s^2 through the speed rows (issue 20)."""
    from wheelrail_ros.model import green_table as gtab
    from wheelrail_ros.model import parameters as prm
    from wheelrail_ros.model import speed_rows as sr
    from wheelrail_ros.model import vehicle_stepper as vs

    model = prm.preset("uic60")
    table = gtab.green_table(track, s.dt, s.memory, s.fmax_hz, s.df_hz, s.nodes,
                             30.0 * s.memory)  # fmt: skip
    n = 8000
    t = (1 + np.arange(2 * n)) * s.dt
    x = 30.0 * t - t**2
    green, _ = gm.cached_green_matrix(track, s)  # the constant-speed default, one wheel
    constant = stepper.Stepper(green, model.wheel, model.contact).rail_rows
    for weights in ("decimated", "mixed", "shaped16"):
        rows = sr.SpeedRows(table, (0.0,), sr.speed_grid(20.0, 30.0, 2.0), weights=weights)
        wall = cpu = float("inf")
        for _ in range(3):
            st = vs.VehicleStepper(rows, model.wheel, model.contact, initial="preloaded",
                                   speed=30.0)  # fmt: skip
            st.advance(position=x[:n])
            w0, c0 = time.perf_counter(), time.process_time()
            st.advance(position=x[n:])
            cpu = min(cpu, time.process_time() - c0)
            wall = min(wall, time.perf_counter() - w0)
        rt = n * s.dt / cpu
        _row(f"varying speed, one wheel braking 30 -> 26 m/s, speed rows '{weights}'", ">= 10x",
             f"{n * s.dt / wall:.1f}x real time wall, {rt:.1f}x CPU",
             f"CPU: {_miss(rt, 10.0, 'ge')}; 20 interpolation terms per step (4 rows x 5 lag "
             f"blocks), {rows.nbytes / 1e6:.1f} MB of weights for 20-30 m/s: "
             f"{rows.nbytes / constant.nbytes:.2f}x the constant-speed default "
             f"('{constant.representation}', {constant.nbytes / 1e6:.1f} MB), target <= 2x"
             )  # fmt: skip


def _own_matrix_rows(args, track, s, wheelrail: str, cache: Path) -> None:  # noqa: ANN001
    """The Green-matrix figures measured here (when bench_green_matrix.py has no --json)."""
    print("\n== default Green matrix, cold ==")
    stages: dict[str, float] = {}
    last = [time.perf_counter(), "start"]

    def progress(stage: str, fraction: float) -> None:
        if stage != last[1]:
            now = time.perf_counter()
            stages[last[1]] = stages.get(last[1], 0.0) + now - last[0]
            last[:] = [now, stage]

    wall, cpu, matrix = _timed(lambda: gm.compute_green_matrix(track, s, progress))
    stages[last[1]] = stages.get(last[1], 0.0) + time.perf_counter() - last[0]
    stage_text = ", ".join(f"{k} {v:.2f}" for k, v in stages.items() if k not in ("start", "done"))
    # Assembly flops: every entry is a 16 x 16 bilinear form (256 multiply-adds).
    gmac = matrix.rail.size * s.nodes**2 / 1e9
    _row("default Green matrix, cold", "<= 2 s", f"{wall:.2f} s wall, {cpu:.2f} s CPU",
         f"stages (wall s): {stage_text}; assembly {gmac:.2f} G multiply-adds")  # fmt: skip
    if not args.no_legacy:
        sys.path.insert(0, str(Path(__file__).parent))
        from legacy_green_matrix import legacy_compute_green_matrix

        lwall, lcpu, old = _timed(lambda: legacy_compute_green_matrix(track, s))
        err = np.abs(old.rail - matrix.rail).max() / np.abs(old.rail).max()
        err_s = np.abs(old.sleeper - matrix.sleeper).max() / np.abs(old.sleeper).max()
        _row("  previous path, same run", "", f"{lwall:.2f} s wall, {lcpu:.2f} s CPU",
             f"new/previous {wall / lwall:.2f}; max difference {err:.1e} (rail), "
             f"{err_s:.1e} (sleeper) of the peak")  # fmt: skip
        del old

    print("\n== a new speed or dt on a track already computed ==")
    gm.cached_green_matrix(track, s, cache)  # the table and the default matrix
    new_speed = gm.GreenMatrixSettings(speed=30.0, dt=25e-6)  # d/(V dt) = 800
    wall, cpu, _ = _timed(lambda: gm.cached_green_matrix(track, new_speed, cache))
    _row("new speed 30 m/s (table cached)", "<= 1 s", f"{wall:.2f} s wall, {cpu:.2f} s CPU",
         "assembly + saving the 800 x 4001 matrix")  # fmt: skip
    new_dt = gm.GreenMatrixSettings(speed=24.0, dt=20e-6)  # 1250 x 5001
    wall, cpu, _ = _timed(lambda: gm.cached_green_matrix(track, new_dt, cache))
    _row("new dt 20 us (receptances cached)", "<= 1 s", f"{wall:.2f} s wall, {cpu:.2f} s CPU",
         "time transform (FFT) + assembly of 1250 x 5001 + saving")  # fmt: skip

    print("\n== peak RSS of a precompute ==")
    env = _child_env(cache / "fresh")
    out = cache / "p.npz"
    wall, cpu, rss = _child([wheelrail, "precompute", "-q", "-o", str(out)], env)
    _row("wheelrail precompute (default, cold)", "<= 0.5 GB",
         f"{rss / 1024:.2f} GB peak RSS, {wall:.2f} s wall", "child process")  # fmt: skip


def _report_details(out: Path) -> tuple[str, str]:
    """The report's own wall time per stage, and its values against the committed report."""
    text = (out / "validation.md").read_text()
    table = text.split("## Wall time", 1)[-1].split("\n## ", 1)[0]
    cells = [ln.strip("| ").split(" | ") for ln in table.splitlines() if ln.startswith("| ")]
    stages = ", ".join(f"{k} {v}" for k, v in cells[1:] if v.replace(".", "").isdigit())
    committed = Path(__file__).parents[1] / "docs" / "validation" / "validation.json"
    if not committed.is_file():
        return stages, "no committed report to compare with"
    new, old = (json.loads(p.read_text()) for p in (out / "validation.json", committed))
    new, old = new.get("quantities", new), old.get("quantities", old)
    worst = 0.0
    for key, entry in old.items():
        if isinstance(entry, dict) and isinstance(entry.get("ours"), float) and key in new:
            a, b = new[key]["ours"], entry["ours"]
            worst = max(worst, abs(a - b) / max(abs(b), 1e-300))
    return stages, f"{len(old)} values, largest relative change from the committed {worst:.1e}"


def _bench_green_rows(args) -> bool:  # noqa: ANN001
    """The Green-matrix figures from h-matrix's bench/bench_green_matrix.py --json, if it has it."""
    script = Path(__file__).parent / "bench_green_matrix.py"
    usage = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True)
    if "--json" not in usage.stdout:
        return False
    print("\n== Green matrix figures (bench/bench_green_matrix.py) ==", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "green.json"
        cmd = [sys.executable, str(script), "--json", str(out)]
        if args.baseline:
            cmd += ["--baseline", args.baseline]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        data = json.loads(out.read_text())
    for r in data["rows"]:
        unit = f" {r['unit']}" if r.get("unit") else ""
        base = "" if r.get("baseline") is None else f" (baseline {r['baseline']:.3g}{unit})"
        met = "target met" if r.get("met") else "target missed"
        _row(r["figure"], r.get("target", ""), f"{r['measured']:.3g}{unit}{base}",
             f"{met}; {r.get('note', '')}".rstrip("; "))  # fmt: skip
    return True


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-legacy", action="store_true", help="skip the previous path")
    parser.add_argument("--report", action="store_true", help="also time `wheelrail report`")
    parser.add_argument("--baseline", default=None, metavar="DIR",
                        help="a source checkout for bench_green_matrix.py to compare with")
    args = parser.parse_args()
    load0 = os.getloadavg()
    print(f"load average at start: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} "
          f"(2 cores); os.cpu_count() = {os.cpu_count()}")  # fmt: skip
    print("OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE in this process: "
          f"{os.environ.get('OPENBLAS_CORETYPE')!r} / {os.environ.get('OPENBLAS_L2_SIZE')!r} "
          "(unset in the child processes)")  # fmt: skip
    model = parameters.preset("uic60")
    track = model.track
    s = gm.GreenMatrixSettings()
    bin_dir = Path(sys.executable).parent
    wheelrail = str(bin_dir / "wheelrail")

    # Warm the numba caches of the kernels (compiled once per install) outside the timing.
    tiny = gt.compute_green_table(track, 1e-4, 0.002, 1000.0, 4.0, 6, 0.6)
    tiny.rail_matrix([0.0], 0.0, 24.0)
    tiny.sleeper_matrix([0.0], 0.0, 24.0)

    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp)
        if not _bench_green_rows(args):
            _own_matrix_rows(args, track, s, wheelrail, cache)
        gm.cached_green_matrix(track, s, cache)  # for the runs below

        print("\n== warm simulate, whole process ==")
        env = _child_env(cache)
        sim = [wheelrail, "simulate", "--duration", "0.5"]
        _child(sim, env)  # warm: the matrix and numba's caches
        jit_env = {**env, "WHEELRAIL_AOT": "0"}
        jit = min((_child(sim, jit_env) for _ in range(3)), key=lambda r: r[0])
        done = subprocess.run([wheelrail, "precompute", "-q", "--kernel"], env=env, check=True,
                              capture_output=True, text=True)  # fmt: skip
        built = done.stdout.strip().splitlines()[-1]
        _child(sim, env)
        aot = min((_child(sim, env) for _ in range(3)), key=lambda r: r[0])
        nb = min(_child([sys.executable, "-c", "import numba"], env)[0] for _ in range(3))
        py = min(_child([sys.executable, "-c", "import numpy"], env)[0] for _ in range(3))
        cli = min(_child([wheelrail, "--help"], env)[0] for _ in range(3))
        _row("wheelrail simulate --duration 0.5, warm (numba JIT kernel)", "<= 0.35 s",
             f"{jit[0]:.2f} s wall (best of 3), {jit[1]:.2f} s CPU",
             f"the path before this change; numba import alone {nb:.2f} s")  # fmt: skip
        _row("the same, kernel compiled ahead (`precompute --kernel`)", "<= 0.35 s",
             f"{aot[0]:.2f} s wall (best of 3), {aot[1]:.2f} s CPU",
             f"wall: {_miss(aot[0], 0.35, 'le')}, CPU: {_miss(aot[1], 0.35, 'le')}; no numba "
             f"import; bound by Python start-up: python + numpy alone {py:.2f} s, `wheelrail "
             f"--help` {cli:.2f} s; {built.split(':')[0]}")  # fmt: skip

    print("\n== stepping one wheel ==")
    green, _ = gm.cached_green_matrix(track, s)
    n = 40000
    x = s.speed * s.dt * np.arange(1, n + 1)
    zr = 12e-6 * np.sin(2.0 * np.pi * x / 0.06)
    flat = ex.parse("flat:depth=1.5e-3,length=0.12,centre=6.3")(x)
    small = dataclasses.replace(green, rail=np.ascontiguousarray(green.rail[:, :8]),
                                sleeper=np.ascontiguousarray(green.sleeper[:, :8]))  # fmt: skip
    fixed = _step_seconds(stepper.Stepper(small, model.wheel, model.contact,
                                          initial="preloaded"), zr)  # fmt: skip
    exact: dict[str, np.ndarray] = {}
    rates: list[float] = []
    for label, kw in (("exact weights (the path before)", {"weights": "exact"}),
                      ("decimated (the default: float32 every 4 steps)", {"weights": "decimated"}),
                      ("shaped16 (16-bit, error feedback)", {"weights": "shaped16"}),
                      ("float32 from lag 1", {"tail_float32_after": s.dt})):  # fmt: skip
        st = stepper.Stepper(green, model.wheel, model.contact, initial="preloaded", **kw)
        wall, cpu = _step_seconds(st, zr)
        errs = []
        for name, z in (("corrugation", zr), ("flat", flat)):
            st.reset()
            force = st.advance(roughness=z)["force"]
            exact.setdefault(name, force)
            errs.append(np.abs(force - exact[name]).max() / np.abs(exact[name]).max())
        row = st.rail_rows.row_bytes(0)
        hist = max(cpu - fixed[1], 1e-9)
        rate = row * n / hist / 1e9
        rt_wall, rt_cpu = n * s.dt / wall, n * s.dt / cpu
        rates.append(rate)
        _row(f"stepping, {label}", ">= 40x, force within 1e-6",
             f"{rt_wall:.1f}x real time wall, {rt_cpu:.1f}x CPU",
             f"force error {errs[0]:.1e} (12 um / 60 mm corrugation), {errs[1]:.1e} (1.5 mm x "
             f"120 mm flat, contact lost); {row / 1024:.1f} KiB per step, {rate:.1f} GB/s in the "
             f"history sums; CPU: {_miss(rt_cpu, 40.0, 'ge')}")  # fmt: skip
    _row("  of which the fixed cost per step (contact solve, state; an 8-lag matrix)", "",
         f"{fixed[1] / n * 1e6:.3f} us CPU per step",
         f"the rest is the history sum, which reads {min(rates):.1f}-{max(rates):.1f} GB/s "
         "whatever the row's size: bound by memory bandwidth (shared)")  # fmt: skip

    print("\n== two wheels (bogie, 2.5 m) ==")
    _bogie_rows(track, s)

    print("\n== varying speed ==")
    _speed_rows(track, s)

    if args.report:
        print("\n== wheelrail report ==")
        with tempfile.TemporaryDirectory() as tmp:
            env = _child_env(Path(tmp) / "cache")
            wall, cpu, rss = _child([wheelrail, "report", "--quiet", "--output", tmp], env)
            stages, same = _report_details(Path(tmp))
            _row("wheelrail report (cold cache)", "<= 40 s, 1.5 GB",
                 f"{wall:.1f} s wall, {cpu:.1f} s CPU, {rss / 1024:.2f} GB peak RSS",
                 f"wall: {_miss(wall, 40.0, 'le')}, CPU: {_miss(cpu, 40.0, 'le')}, memory: "
                 f"{_miss(rss / 1024, 1.5, 'le')}; wall s per stage: {stages}; {same}")  # fmt: skip
            shutil.rmtree(tmp, ignore_errors=True)

    load1 = os.getloadavg()
    print(f"\nload average at end: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}\n")
    print("| what | target | measured | notes |")
    print("|---|---|---|---|")
    for row in ROWS:
        print("| " + " | ".join(row) + " |")
    print(f"\nload average {load0[0]:.1f} at start, {load1[0]:.1f} at end (2 cores)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
