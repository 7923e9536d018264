"""Issue-15 figures of the Green matrix and its file, against a baseline tree (not a test).

Each figure is measured in fresh child processes, for this tree and (with
``--baseline DIR``, a checkout of the code to compare with, e.g. a ``git worktree``
of main before a change) for the baseline in the same run, alternating:

* ``cold``: ``compute_green_matrix`` for the default settings (UIC60, 24 m/s,
  25 us, 0.1 s, 2872 Hz, df 2 Hz, 16 nodes: 1000 x 4001), numba kernels warmed
  on a tiny table first; wall and CPU time and the stages (receptance at the
  node pairs, time transform, rail and sleeper assembly);
* ``new speed`` (30 m/s) and ``new dt`` (20 us) with the first matrix's table
  cached (``cached_green_matrix`` of the default into a fresh cache, in one child)
  and, where the tree has it, the Green kernels compiled ahead of time into that
  cache (``model/_aot_green``, as ``wheelrail precompute --kernel`` does): the call
  in a fresh child each, with no warm-up, as a user's next
  ``wheelrail precompute --speed 30`` makes it (whether numba was imported is
  reported); the same with ``WHEELRAIL_AOT=0`` (numba imported and its kernels
  loaded from numba's cache inside the call); the two calls again in a child with
  numba warm; and, as after a fresh install (``NUMBA_CACHE_DIR`` and the cache new
  directories, no compiled module), the default precompute (compiling what it
  uses) then the new speed in its own process;
* ``precompute RSS``: peak RSS of ``wheelrail precompute -o FILE`` (default);
* ``load``: ``load_green_matrix`` of the default file, in-process (best of 5,
  after one load that verifies and records the checksum), and a whole process
  that imports the package and loads the file (best of 3);
* ``accuracy``: the largest difference of the rail and sleeper matrices from the
  baseline's, relative to their peaks: the cold default, and the new speed and new
  dt made in the fresh processes.

Bounds printed beside a missed target: the matrix products' flops against this
machine's dgemm rate (measured here), and what is left (Python, kernels).

Output: the lines as it goes, then a markdown table ``| figure | target | baseline |
this tree | met? | bound / note |`` with the load average; ``--json FILE`` also
writes the rows as a JSON list of objects with the keys ``figure``, ``target``,
``target_value``, ``unit``, ``baseline``, ``measured``, ``met``, ``note`` (numbers in
s or GB; ``baseline`` null without ``--baseline``), for ``bench/run_all.py``.
Child processes run with OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE unset.

``--convergence`` adds the earlier study (nodes, df, band limit; minutes).

Run against the installed package (``./scripts/test.sh`` installs it)::

    git worktree add /tmp/base <commit>
    .venv/bin/python bench/bench_green_matrix.py --baseline /tmp/base [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

_WARM = """
from wheelrail_ros.model import green_matrix as gm, green_table as gt, parameters
track = parameters.preset("uic60").track
tiny = gt.compute_green_table(track, 1e-4, 0.002, 1000.0, 4.0, 6, 0.6)
tiny.rail_matrix([0.0, 0.0024], 0.0, 24.0); tiny.sleeper_matrix([0.0, 0.0024], 0.0, 24.0)
"""

_COLD = _WARM + """
import json, resource, sys, time
stages, last = {}, [time.perf_counter(), "start"]
def progress(stage, fraction):
    if stage != last[1]:
        now = time.perf_counter()
        stages[last[1]] = stages.get(last[1], 0.0) + now - last[0]
        last[:] = [now, stage]
s = gm.GreenMatrixSettings()
w, c = time.perf_counter(), time.process_time()
m = gm.compute_green_matrix(track, s, progress)
wall, cpu = time.perf_counter() - w, time.process_time() - c
stages[last[1]] = stages.get(last[1], 0.0) + time.perf_counter() - last[0]
import numpy as np
np.save(sys.argv[1] + ".rail.npy", m.rail); np.save(sys.argv[1] + ".sleeper.npy", m.sleeper)
print(json.dumps({"wall": wall, "cpu": cpu, "stages": stages}))
"""

_FIRST = """
from wheelrail_ros.model import green_matrix as gm, parameters
gm.cached_green_matrix(parameters.preset("uic60").track, gm.GreenMatrixSettings())
"""

# One new matrix in a fresh process, as a user's `wheelrail precompute --speed 30` makes
# it: no warm-up, so the call pays numba's import and kernel loading (from its cache).
_FRESH = """
import json, os, sys, time
w0, c0 = time.perf_counter(), time.process_time()
from wheelrail_ros.model import green_matrix as gm, parameters
track = parameters.preset("uic60").track
s = gm.GreenMatrixSettings(**json.loads(sys.argv[1]))
w, c = time.perf_counter(), time.process_time()
m, _ = gm.cached_green_matrix(track, s)
w1, c1 = time.perf_counter(), time.process_time()
if len(sys.argv) > 2:  # keep the matrix for the accuracy check (outside the timing)
    import numpy as np
    np.save(sys.argv[2], np.stack([m.rail, m.sleeper]))
print(json.dumps({"wall": w1 - w, "cpu": c1 - c, "process": w1 - w0,
                  "numba": "numba" in sys.modules}))
"""

# The Green kernels compiled ahead of time (model/_aot_green.py), where the tree has them.
_BUILD = """
import json, time
w = time.perf_counter()
try:
    from wheelrail_ros.model import _aot_green
except ImportError:
    print(json.dumps({"built": False}))
else:
    _aot_green.build()
    print(json.dumps({"built": True, "seconds": time.perf_counter() - w}))
"""

# The same calls in a process that has numba and the kernels loaded already.
_WARM_NEW = _WARM + """
import json, sys, time
out = {}
for name, kw in json.loads(sys.argv[1]).items():
    w, c = time.perf_counter(), time.process_time()
    gm.cached_green_matrix(track, gm.GreenMatrixSettings(**kw))
    out[name] = [time.perf_counter() - w, time.process_time() - c]
print(json.dumps(out))
"""
_NEW_SETTINGS = {"speed": {"speed": 30.0}, "dt": {"dt": 20e-6}}


def _new_settings(tree: Path | None, cache: Path, fresh_numba: Path | None) -> dict:
    """New speed and new dt on a cached track: fresh processes, then numba warm."""
    env = _env(tree, cache)
    _run(_FIRST, [], env)  # the default matrix: the table and receptances cached

    def forget() -> None:  # the new matrices (and the new dt's table) again not cached
        for f in cache.iterdir():
            if f.name.startswith("green-") or f.name.startswith("table-"):
                if f.stat().st_mtime_ns > made:
                    f.unlink()

    made = max(f.stat().st_mtime_ns for f in cache.iterdir())
    built, _ = _run(_BUILD, [], env)  # as `wheelrail precompute --kernel` would
    out = {}
    for name, kw in _NEW_SETTINGS.items():
        keep = [str(cache.parent / f"{cache.name}-{name}.npy")]
        out[name], _ = _run(_FRESH, [json.dumps(kw), *keep], env)
        out[name].update(matrix=keep[0], aot=built.get("built", False))
        forget()
        if built.get("built"):  # the same without the compiled module: numba's JIT kernels
            jit, _ = _run(_FRESH, [json.dumps(kw)], {**env, "WHEELRAIL_AOT": "0"})
            out[name]["jit"] = jit
            forget()
    warm, _ = _run(_WARM_NEW, [json.dumps(_NEW_SETTINGS)], env)
    for name, (wall, cpu) in warm.items():
        out[name].update(warm_wall=wall, warm_cpu=cpu)
    if fresh_numba is not None:
        # After a fresh install (numba's cache and the wheelrail cache empty): the first
        # precompute compiles the kernels it uses; then the new speed, in its own process.
        env = dict(_env(tree, cache.with_name(cache.name + "-install")),
                   NUMBA_CACHE_DIR=str(fresh_numba))  # fmt: skip
        _, first = _run(_FIRST, [], env)
        out["speed"]["install"], _ = _run(_FRESH, [json.dumps(_NEW_SETTINGS["speed"])], env)
        out["speed"]["install"]["first"] = first
    return out


_LOAD = """
import json, sys, time
from wheelrail_ros.model import green_matrix as gm
gm.load_green_matrix(sys.argv[1])  # verifies (and, v2, records) the checksum
best = 1e9
for _ in range(5):
    w = time.perf_counter()
    gm.load_green_matrix(sys.argv[1])
    best = min(best, time.perf_counter() - w)
print(json.dumps({"load": best}))
"""

_PROCESS = """
import sys
from wheelrail_ros.model import green_matrix as gm
m = gm.load_green_matrix(sys.argv[1])
float(m.rail[0, 0])
"""

_PRECOMPUTE = """
import sys
from wheelrail_ros.cli import main
sys.exit(main(["precompute", "-q", "-o", sys.argv[1]]))
"""

_GEMM = """
import json, time, numpy as np
a, b = np.random.rand(1280, 1437), np.random.rand(1437, 4001)
best = min((lambda w: (a @ b, time.perf_counter() - w)[1])(time.perf_counter()) for _ in range(3))
print(json.dumps({"gflops": 2 * a.shape[0] * a.shape[1] * b.shape[1] / best / 1e9}))
"""


def _env(tree: Path | None, cache: Path) -> dict[str, str]:
    drop = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "PYTHONPATH")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env["WHEELRAIL_CACHE_DIR"] = str(cache)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    return env


def _run(code: str, args: list[str], env: dict[str, str]) -> tuple[dict, float]:
    """Run a snippet in a child; return (its last JSON line or {}, wall s)."""
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code), *args], env=env, capture_output=True,
        text=True, check=False, cwd=tempfile.gettempdir(),
    )  # fmt: skip
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"child failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    return (json.loads(lines[-1]) if lines else {}), wall


def _rss_child(code: str, args: list[str], env: dict[str, str]) -> float:
    """Peak RSS (GB) of one child (wait4's accounting)."""
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code), *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            cwd=tempfile.gettempdir())  # fmt: skip
    _, status, usage = os.wait4(proc.pid, 0)
    if status != 0:
        raise SystemExit(f"child failed: {proc.stderr.read()[-3000:]}")
    return usage.ru_maxrss / 2**20


def main(argv: list[str] | None = None) -> int:  # noqa: C901, PLR0915
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, default=None,
                        help="source tree of the code to compare with (put on PYTHONPATH)")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    parser.add_argument("--repeats", type=int, default=2, help="cold computes per tree (2)")
    parser.add_argument("--convergence", action="store_true", help="also the convergence study")
    args = parser.parse_args(argv)
    load0 = os.getloadavg()
    print(f"load average at start: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} (2 cores, shared)")
    trees = {"this tree": None}
    if args.baseline is not None:
        trees = {"baseline": args.baseline.resolve(), "this tree": None}
    results: dict[str, dict] = {name: {} for name in trees}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        gemm, _ = _run(_GEMM, [], _env(None, tmp / "c"))
        print(f"dgemm 1280 x 1437 x 4001 here: {gemm['gflops']:.1f} GFLOP/s")
        for rep in range(args.repeats):
            for name, tree in trees.items():
                out, _ = _run(_COLD, [str(tmp / name)], _env(tree, tmp / f"cold-{name}"))
                best = results[name].get("cold")
                if best is None or out["wall"] < best["wall"]:
                    results[name]["cold"] = out
                stages = ", ".join(f"{k} {v:.2f}" for k, v in out["stages"].items()
                                   if k not in ("start", "done"))  # fmt: skip
                print(f"[{rep}] {name}: cold {out['wall']:.2f} s wall, {out['cpu']:.2f} s CPU "
                      f"({stages})", flush=True)  # fmt: skip
        for name, tree in trees.items():
            new = _new_settings(tree, tmp / f"new-{name}", tmp / f"numba-{name}")
            results[name].update(new_speed=new["speed"], new_dt=new["dt"])
            for what, r in new.items():
                kind = "kernels compiled ahead" if r["aot"] else "numba JIT"
                print(f"{name}: new {what}, fresh process ({kind}, numba imported: "
                      f"{r.get('numba')}): call {r['wall']:.2f} s wall, {r['cpu']:.2f} s CPU "
                      f"(whole process {r['process']:.2f} s); numba warm: "
                      f"{r['warm_wall']:.2f} s wall, {r['warm_cpu']:.2f} s CPU", flush=True)
                if "jit" in r:
                    print(f"{name}: new {what}, fresh process without the compiled module "
                          f"(WHEELRAIL_AOT=0): call {r['jit']['wall']:.2f} s wall, "
                          f"{r['jit']['cpu']:.2f} s CPU", flush=True)  # fmt: skip
            first = new["speed"]["install"]
            print(f"{name}: after a fresh install (numba cache empty), the default precompute "
                  f"{first['first']:.2f} s (whole process, compiling); then the new speed: call "
                  f"{first['wall']:.2f} s wall, {first['cpu']:.2f} s CPU", flush=True)
            path = tmp / f"p-{name}.file"
            rss = _rss_child(_PRECOMPUTE, [str(path)], _env(tree, tmp / f"p-{name}"))
            results[name]["rss"] = rss
            out, _ = _run(_LOAD, [str(path)], _env(tree, tmp / f"p-{name}"))
            env = _env(tree, tmp / f"p-{name}")
            walls = [_run(_PROCESS, [str(path)], env)[1] for _ in range(3)]
            imports = [_run("import numpy", [], _env(tree, tmp))[1] for _ in range(3)]
            results[name].update(load=out["load"], process=min(walls), python=min(imports))
            print(f"{name}: precompute peak RSS {rss:.2f} GB; load {out['load'] * 1e3:.1f} ms; "
                  f"process import + load {min(walls):.2f} s (python + numpy alone "
                  f"{min(imports):.2f} s)", flush=True)  # fmt: skip
        if "baseline" in trees:
            import numpy as np

            acc = {}
            for part in ("rail", "sleeper"):
                a = np.load(tmp / f"baseline.{part}.npy")
                b = np.load(tmp / f"this tree.{part}.npy")
                acc[part] = float(np.abs(a - b).max() / np.abs(a).max())
            for what in ("speed", "dt"):  # the new matrices (resampled table for the dt)
                a = np.load(results["baseline"][f"new_{what}"]["matrix"])
                b = np.load(results["this tree"][f"new_{what}"]["matrix"])
                acc[f"new {what}"] = float(np.abs(a - b).max() / np.abs(a).max())
            results["this tree"]["accuracy"] = acc
            print(f"max difference from the baseline, of the peak: rail {acc['rail']:.1e}, "
                  f"sleeper {acc['sleeper']:.1e}; new speed {acc['new speed']:.1e}, new dt "
                  f"{acc['new dt']:.1e} (rail and sleeper)")  # fmt: skip
    load1 = os.getloadavg()
    rows = _rows(results, gemm["gflops"])
    print(f"\nload average at end: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}\n")
    print("| figure | target | baseline | this tree | met? | bound / note |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        base = "" if r["baseline"] is None else f"{r['baseline']:.3g} {r['unit']}"
        print(f"| {r['figure']} | {r['target']} | {base} | {r['measured']:.3g} {r['unit']} | "
              f"{'yes' if r['met'] else 'no'} | {r['note']} |")  # fmt: skip
    print(f"\nload average {load0[0]:.1f} at start, {load1[0]:.1f} at end (2 cores, shared)")
    if args.json is not None:
        args.json.write_text(json.dumps({"load_average": [load0[0], load1[0]], "rows": rows},
                                        indent=1))  # fmt: skip
    if args.convergence:
        _convergence()
    return 0


def _rows(results: dict[str, dict], gflops: float) -> list[dict]:
    new = results["this tree"]
    base = results.get("baseline", {})
    cold = new["cold"]
    stages = cold["stages"]
    # The time transform is one product (node pairs x nf) by (nf x lags); the assembly
    # is 16 x 16 multiply-adds per rail entry.
    transform_flops = 2 * (5 * 256 + 5 * 16) * 1437 * 4001
    floor = transform_flops / (gflops * 1e9)
    rows = []

    def row(figure, target, value, unit, measured, baseline, note):  # noqa: ANN001, ANN202
        met = measured <= value
        if not met:
            note = f"missed by {measured - value:.2g} {unit} ({measured / value:.2f}x); " + note
        rows.append({"figure": figure, "target": target, "target_value": value, "unit": unit,
                     "baseline": baseline, "measured": measured, "met": met, "note": note})

    skip = ("start", "done")
    stage_note = ", ".join(f"{k} {v:.2f} s" for k, v in stages.items() if k not in skip)
    row("default Green matrix, cold", "<= 2 s", 2.0, "s", cold["wall"],
        base.get("cold", {}).get("wall"),
        f"{stage_note}; time transform at dgemm rate {floor:.2f} s (flops); receptance and "
        "assembly are numpy/numba kernels (Python overhead small)")  # fmt: skip
    for key, figure, work in (
        ("new_speed", "new speed on a cached track (30 m/s)",
         "assembly of 800 x 4001 + writing the file"),
        ("new_dt", "new dt on a cached track (20 us)",
         "resampling the cached 25 us table + assembly 1250 x 5001 + writing the matrix"),
    ):  # fmt: skip
        r, b = new[key], base.get(key, {})
        how = ("kernels compiled ahead of time (model/_aot_green), numba not imported"
               if r["aot"] and not r.get("numba") else "numba loaded from its cache")
        row(figure + ", fresh process", "<= 1 s", 1.0, "s", r["wall"], b.get("wall"),
            f"{r['cpu']:.2f} s CPU; the call in a fresh process (no warm-up), {how}; "
            f"{work}")  # fmt: skip
        if "jit" in r:
            row(figure + ", fresh process, numba JIT", "<= 1 s", 1.0, "s", r["jit"]["wall"],
                b.get("wall"), f"{r['jit']['cpu']:.2f} s CPU; WHEELRAIL_AOT=0 (the compiled "
                "module not used): numba imported and its kernels loaded from its cache")
        row(figure + ", numba warm", "<= 1 s", 1.0, "s", r["warm_wall"], b.get("warm_wall"),
            f"{r['warm_cpu']:.2f} s CPU; numba and the kernels already loaded")
    first = new["new_speed"]["install"]
    row("new speed after a fresh install", "(no multi-second compile)", 1.0, "s", first["wall"],
        base.get("new_speed", {}).get("install", {}).get("wall"),
        f"{first['cpu']:.2f} s CPU; numba's cache empty before the first (default) precompute, "
        f"which took {first['first']:.1f} s with its compiles; the new speed compiles nothing "
        "more if the table's array type is the one compiled")  # fmt: skip
    row("precompute peak RSS", "<= 0.5 GB", 0.5, "GB", new["rss"], base.get("rss"),
        "whole process (imports ~0.2 GB)")
    row("load the default matrix", "(mapped)", 0.35, "s", new["load"], base.get("load"),
        "in-process, checksum recorded")
    row("import + load, whole process", "(simulate <= 0.35 s)", 0.35, "s", new["process"],
        base.get("process"), f"python + numpy alone {new['python']:.2f} s")
    if "accuracy" in new:
        acc = new["accuracy"]
        row("rail matrix vs baseline", "<= 1e-9 of peak", 1e-9, "", acc["rail"], None,
            f"sleeper {acc['sleeper']:.1e}")
        for what in ("speed", "dt"):
            row(f"new {what} matrix vs baseline", "<= 1e-9 of peak", 1e-9, "",
                acc[f"new {what}"], None, "rail and sleeper, fresh process")
    return rows


def _convergence() -> None:
    """The nodes / df / band-limit study (see docs/green_matrix.md)."""
    import dataclasses

    import numpy as np

    from wheelrail_ros.model import green_matrix as gm
    from wheelrail_ros.model import impulse, parameters

    track = parameters.preset("uic60").track
    default = gm.GreenMatrixSettings()
    matrix = gm.compute_green_matrix(track, default)
    rng = np.random.default_rng(0)
    i = rng.integers(0, matrix.n_positions, 40)
    j = rng.integers(0, matrix.n_lags, 40)
    v, dt = default.speed, default.dt
    exact = np.diagonal(impulse.real_green_function(track, i * v * dt, (i - j) * v * dt, j * dt))
    peak0 = np.abs(matrix.rail[0]).max()
    print("\n== nodes (40 random entries, of the row-0 peak) ==")
    for nodes in (8, 10, 12, 16):
        m = matrix if nodes == 16 else gm.compute_green_matrix(
            track, dataclasses.replace(default, nodes=nodes))
        print(f"nodes {nodes:2d}: max error {np.abs(m.rail[i, j] - exact).max() / peak0:.2e}")
    small = gm.GreenMatrixSettings(dt=1e-4, memory=0.1)
    ref = gm.compute_green_matrix(track, dataclasses.replace(small, df_hz=1.0)).rail
    print("\n== df (dt 0.1 ms; max |G(df) - G(1 Hz)| / peak) ==")
    for df in (8.0, 4.0, 2.0):
        m = gm.compute_green_matrix(track, dataclasses.replace(small, df_hz=df)).rail
        print(f"df {df:g} Hz: {np.abs(m - ref).max() / np.abs(ref).max():.2e}")


if __name__ == "__main__":
    raise SystemExit(main())
