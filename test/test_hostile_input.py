"""Careless and hostile input to the installed ``wheelrail`` command, as a stranger would type it.

Each case runs the real console script in a subprocess and asserts the exit
status, one ``wheelrail: error:`` line (other stderr lines are the command's
own ``wheelrail:`` log lines), no traceback, and a bounded run time (the
subprocess timeout, not a timing assertion). Matrices are cheap (dt 1e-4,
memory 0.02-0.05 s, band 1000-2000 Hz): no case computes the 15 s default.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from wheelrail_ros.model import cache, parameters
from wheelrail_ros.model import excitation as ex
from wheelrail_ros.model import green_matrix as gm

CHEAP = ["--dt", "1e-4", "--memory", "0.02", "--fmax", "1000", "--df", "4", "--nodes", "10"]
TIMEOUT = 120  # s; generous on a loaded 2-core machine, but a runaway run would hit it


def _find_script() -> str | None:
    here = Path(sys.executable).parent / "wheelrail"
    return str(here) if here.exists() else shutil.which("wheelrail")


@pytest.fixture(scope="module")
def script() -> str:
    exe = _find_script()
    if exe is None:
        pytest.skip("`wheelrail` is not installed (run through ./scripts/test.sh)")
    return exe


@pytest.fixture(scope="module")
def shared_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("hostile-cache")


def run(script, *args, cwd, cache_dir, env=None, timeout=TIMEOUT):
    full = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    full.update({"MPLBACKEND": "Agg", "WHEELRAIL_CACHE_DIR": str(cache_dir)})
    full.update(env or {})
    return subprocess.run(
        [script, *args], cwd=cwd, env=full, capture_output=True, text=True, timeout=timeout
    )


def error_line(proc, status=2) -> str:
    """The one error line of a refused or stopped run."""
    err = proc.stderr
    assert proc.returncode == status, (proc.returncode, err, proc.stdout[-500:])
    assert "Traceback" not in err and "Error:" not in err.replace("wheelrail: error:", "")
    lines = err.strip().splitlines()
    assert lines and all(line.startswith("wheelrail: ") for line in lines), err
    errors = [line for line in lines if line.startswith("wheelrail: error: ")]
    assert len(errors) == 1 and errors[0] == lines[-1], err
    return errors[0]


def warnings(proc) -> list[str]:
    assert "Traceback" not in proc.stderr
    return [ln for ln in proc.stderr.splitlines() if ln.startswith("wheelrail: warning: ")]


# ------------------------------------------------------------------ refused before any work


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["green", "--x", "0.3", "--xi", "0.3", "--df", "1e-6"], ["--df 1e-06", "TB"]),
        (["simulate", "--memory", "1e6", "--duration", "1"], ["--memory", "memory"]),
        (["receptance", "--points", "100000000"], ["--points 100000000", "GB"]),
        (["receptance", "--sleepers", "100000"], ["--sleepers 100000", "memory"]),
        (["precompute", "--nodes", "100000"], ["--nodes 100000", "memory"]),
        (["precompute", "--df", "1e-5", "--dt", "1e-4", "--memory", "0.02"], ["--df"]),
        (["receptance", "--x", "1e19"], ["--x", "sleeper bay"]),
        (["green", "--xi", "-1e300"], ["--xi", "sleeper bay"]),
        (["simulate", "--duration", "0.1", "--start", "1e12"], ["--start", "sleeper bay"]),
        (["simulate", "--duration", "0.2", "--contact", "-1e11"], ["--contact", "C_H > 0"]),
        (["simulate", "--duration", "0.2", "--contact", "-inf"], ["--contact"]),
        (["cosim", "--duration", "1e6"], ["--duration 1e+06", "steps"]),
        (["simulate", "--duration", "1e9", *CHEAP], ["duration", "steps"]),
        (["simulate", "--duration", "0.1", "--excitation",
          "flat:depth=1e-4,length=0.06,centre=1,centre=2"], ["duplicate field 'centre'"]),
        (["simulate", "--duration", "0.1", "--excitation", "sine:wavelength=0.1,,amplitude"],
         ["bad field"]),
        (["receptance", "--at-sleeper", "--x", "0.3"], ["--at-sleeper", "multiple of the bay"]),
        (["harmonic", "--linear", "0"], ["--linear", "> 0"]),
        (["harmonic", "--points", "100000000"], ["--points 100000000", "memory"]),
        (["cosim", "--green", "g.npz", "--memory", "0.05"], ["--memory", "--green"]),
    ],
    ids=["green-df", "sim-memory", "rec-points", "rec-sleepers", "pre-nodes", "pre-df",
         "rec-x-huge", "green-xi-huge", "sim-start-huge", "contact-negative", "contact-ninf",
         "cosim-duration", "sim-duration", "duplicate-field", "empty-field", "at-sleeper",
         "harmonic-linear", "harmonic-points", "cosim-memory-green"],
)  # fmt: skip
def test_refused_before_any_work(script, tmp_path, args, needles):
    proc = run(script, *args, cwd=tmp_path, cache_dir=tmp_path / "cache")
    line = error_line(proc)
    for needle in needles:
        assert needle in line, line
    assert proc.stdout == ""
    # Nothing was computed into the cache.
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").glob("*.wrgm"))


def test_memory_limit_variable_is_honoured(script, tmp_path):
    proc = run(script, "receptance", "--points", "20000", cwd=tmp_path, cache_dir=tmp_path,
               env={"WHEELRAIL_MAX_MEMORY": "50M"})  # fmt: skip
    line = error_line(proc)
    assert "--points 20000" in line and "$WHEELRAIL_MAX_MEMORY" in line
    proc = run(script, "receptance", "--points", "20", cwd=tmp_path, cache_dir=tmp_path,
               env={"WHEELRAIL_MAX_MEMORY": "lots"})  # fmt: skip
    assert "WHEELRAIL_MAX_MEMORY" in error_line(proc)


# ------------------------------------------------------------------ the cache


@pytest.mark.parametrize("kind", ["file", "under-a-file"])
def test_unusable_cache_dir_is_found_before_computing(script, tmp_path, kind):
    blocker = tmp_path / "blocker"
    blocker.write_text("not a directory")
    where = blocker if kind == "file" else blocker / "cache"
    proc = run(script, "precompute", *CHEAP, cwd=tmp_path, cache_dir=where)
    line = error_line(proc)
    assert "WHEELRAIL_CACHE_DIR" in line and str(where) in line
    assert "computing" not in proc.stderr and "green matrix:" not in proc.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_read_only_cache_dir(script, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        proc = run(script, "precompute", *CHEAP, cwd=tmp_path, cache_dir=ro)
        assert "WHEELRAIL_CACHE_DIR" in error_line(proc)
    finally:
        ro.chmod(0o755)


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_cache_logs_cleans_and_recomputes(script, tmp_path):
    c = tmp_path / "cache"
    c.mkdir()
    # A temporary left by a killed run (its pid is gone) is removed on the next miss.
    stale = cache._temporary_name(c / "green-0123.npz")
    stale = stale.with_name(re.sub(r"\.\d+\.", f".{_dead_pid()}.", stale.name, count=1))
    stale.write_bytes(b"\0" * 100000)
    first = run(script, "precompute", *CHEAP, cwd=tmp_path, cache_dir=c)
    assert first.returncode == 0, first.stderr
    path = Path(first.stdout.splitlines()[0])
    assert not stale.exists() and "killed run" in first.stderr
    # Off a terminal: a line per stage, ending in done; and why it computes.
    assert "not in the cache; computing" in first.stderr and "done, 100%" in first.stderr
    # A hit names its file.
    second = run(script, "precompute", *CHEAP, cwd=tmp_path, cache_dir=c)
    assert second.returncode == 0 and "reused" in second.stdout
    assert f"cache hit, {path}" in second.stderr
    # A damaged entry is recomputed, saying why.
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    third = run(script, "precompute", *CHEAP, cwd=tmp_path, cache_dir=c)
    assert third.returncode == 0 and "computed" in third.stdout
    (warning,) = warnings(third)
    assert "recomputing" in warning and str(path) in warning and "corrupt" in warning
    assert not list(c.glob("*.tmp"))


def test_concurrent_precomputes_compute_once(script, tmp_path):
    c = tmp_path / "cache"
    full = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    full["WHEELRAIL_CACHE_DIR"] = str(c)
    args = [script, "precompute", *CHEAP, "--memory", "0.03"]
    procs = [
        subprocess.Popen(args, cwd=tmp_path, env=full, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)  # fmt: skip
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=TIMEOUT) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    summaries = sorted(out.splitlines()[1].split(":")[0] for out, _ in outs)
    assert summaries == ["green matrix computed", "green matrix reused"]
    assert len(list(c.glob("green-*.wrgm"))) == 1


# ------------------------------------------------------------------ files


@pytest.fixture(scope="module")
def cheap_file(tmp_path_factory):
    track = parameters.preset("uic60").track
    settings = gm.GreenMatrixSettings(speed=24, dt=1e-4, memory=0.05, fmax_hz=2000, df_hz=4,
                                      nodes=10)  # fmt: skip
    path = tmp_path_factory.mktemp("files") / "cheap.npz"
    gm.compute_green_matrix(track, settings).save(path, version=1)  # v1: forged below as .npz
    return path


def test_matrix_with_edited_speed_and_recomputed_hash_is_refused(script, tmp_path, cheap_file):
    with np.load(cheap_file) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(str(arrays["metadata_json"]))
    meta["settings"]["speed"] = 30.0
    text = json.dumps(meta, sort_keys=True)
    arrays["metadata_json"] = np.array(text)
    arrays["metadata_sha256"] = np.array(gm._sha256(text.encode()))
    forged = tmp_path / "forged.npz"
    np.savez(forged, **arrays)
    proc = run(script, "simulate", "--green", str(forged), "--duration", "0.1",
               cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
    line = error_line(proc)
    assert str(forged) in line and "shape" in line and "does not match its settings" in line


def _profile(path: Path, rows, header=None):
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        if header:
            w.writerow(header)
        w.writerows(rows)
    return path


def test_profile_columns_must_be_named(script, tmp_path, cheap_file):
    rows = [(0.01 * i, 1e-6 * np.sin(i / 5), 7.0) for i in range(1000)]
    three = _profile(tmp_path / "three.csv", rows, header=["x", "z", "speed"])
    sim = ["simulate", "--green", str(cheap_file), "--duration", "0.1", "--start", "1.2", "-q"]
    proc = run(script, *sim, "--excitation", f"profile:{three}", cwd=tmp_path,
               cache_dir=tmp_path)  # fmt: skip
    line = error_line(proc)
    assert "3 columns (x, z, speed)" in line and "columns=" in line
    ok = run(script, *sim, "--excitation", f"profile:{three},columns=x,z", "--json",
             cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["force_rms_dynamic_n"] > 0.0
    bad = run(script, *sim, "--excitation", f"profile:{three},columns=x,height",
              cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
    assert "no column 'height'" in error_line(bad)


def test_binary_profile_names_the_file(script, tmp_path):
    blob = tmp_path / "blob.csv"
    blob.write_bytes(bytes(range(256)) * 20)
    proc = run(script, "simulate", "--duration", "0.1", "--excitation", f"profile:{blob}",
               cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
    line = error_line(proc)
    assert str(blob) in line and "not a text CSV" in line


# ------------------------------------------------------------------ runs that go wrong


@pytest.mark.parametrize(
    ("contact", "reason", "more"),
    [("1e300", "beyond the bound", ()), ("1e18", "", ()), ("1e18", "chatter", ("--wheels", "0"))],
    ids=["1e300", "1e18", "1e18-wheels"],
)
def test_divergence_exits_3_and_keeps_the_output(script, tmp_path, cheap_file, contact, reason,
                                                 more):  # fmt: skip
    out = tmp_path / "run.csv"
    proc = run(script, "simulate", "--green", str(cheap_file), "--duration", "0.2",
               "--contact", contact, "-o", str(out), *more, cwd=tmp_path,
               cache_dir=tmp_path)  # fmt: skip
    line = error_line(proc, status=3)
    assert "diverged at t = " in line and reason in line and str(out) in line
    t_stop = float(re.search(r"diverged at t = ([0-9.e+-]+) s", line).group(1))
    rows = out.read_text().splitlines()
    assert rows[0].startswith("time_s")
    times = [float(r.split(",")[0]) for r in rows[1:]]
    assert all(t < t_stop for t in times)
    assert proc.stdout == ""


def test_short_run_shrinks_the_window_with_a_note(script, tmp_path, cheap_file):
    proc = run(script, "simulate", "--green", str(cheap_file), "--duration", "0.06", "--json",
               cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    (warning,) = warnings(proc)
    assert "shrinks" in warning
    assert json.loads(proc.stdout)["bays"] >= 1


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ("flat:depth=1e-4,length=1e-9,centre=1", "cannot resolve"),
        ("sine:wavelength=0.01,amplitude=1e-6", "above the band limit"),
    ],
)
def test_unresolvable_excitations_warn(script, tmp_path, cheap_file, spec, needle):
    proc = run(script, "simulate", "--green", str(cheap_file), "--duration", "0.1", "-q",
               "--excitation", spec, cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    (warning,) = warnings(proc)
    assert needle in warning


def test_every_suggested_dt_works(script, tmp_path):
    c = tmp_path / "cache"
    proc = run(script, "precompute", *CHEAP, "--speed", "35", cwd=tmp_path, cache_dir=c)
    line = error_line(proc)
    dt = re.search(r"nearest valid --dt is d/\(V\*\d+\) = ([0-9.e+-]+) s", line).group(1)
    cheap = list(CHEAP)
    cheap[1] = dt
    ok = run(script, "precompute", *cheap, "--speed", "35", cwd=tmp_path, cache_dir=c)
    assert ok.returncode == 0, ok.stderr
    assert "rounded to" in ok.stderr and "whole number" in ok.stderr


def test_plot_alone_prints_no_table(script, tmp_path):
    png = tmp_path / "r.png"
    proc = run(script, "receptance", "--points", "20", "--plot", str(png), cwd=tmp_path,
               cache_dir=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"receptance plot written to {png}"
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_option_aliases(script, tmp_path):
    for flag in ("--at-sleeper", "--sleeper"):
        proc = run(script, "receptance", flag, "--x", "0", "--points", "4", "--json",
                   cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert json.loads(proc.stdout)["sleeper"] is True
    for flag in ("--linear", "--kh"):
        proc = run(script, "harmonic", flag, "2e9", "--points", "20", "--json",
                   cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert json.loads(proc.stdout)["contact_stiffness_n_per_m"] == 2e9


def test_cosim_stable_only_if_bounded_and_accurate(script, tmp_path, cheap_file):
    proc = run(script, "cosim", "--green", str(cheap_file), "--case", "flat", "--duration",
               "0.1", "--step", "1e-4", "--step", "2e-3", "--json",
               cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    threshold = data["stable_error_threshold"]
    assert 0 < threshold < 1
    for row in data["runs"]:
        accurate = row["error"] is not None and row["error"] < threshold
        assert row["stable"] == (row["bounded"] and accurate)
    text = run(script, "cosim", "--green", str(cheap_file), "--case", "flat", "--duration",
               "0.1", "--step", "2e-3", cwd=tmp_path, cache_dir=tmp_path)  # fmt: skip
    assert f"< {threshold:g}" in text.stdout


def test_interrupted_run_leaves_no_partial_matrix(script, tmp_path):
    # SIGKILL in the middle of a precompute: the cache holds no half-written entry,
    # and the next run cleans what the killed one left and completes.
    c = tmp_path / "cache"
    full = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    full["WHEELRAIL_CACHE_DIR"] = str(c)
    proc = subprocess.Popen([script, "precompute", *CHEAP, "--memory", "0.04"], env=full,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline and proc.poll() is None:
        if c.exists() and any(c.iterdir()):
            break
        time.sleep(0.02)
    proc.kill()
    proc.wait(timeout=30)
    assert not any(gm.load_green_matrix(p) is None for p in c.glob("green-*.wrgm"))
    again = run(script, "precompute", *CHEAP, "--memory", "0.04", cwd=tmp_path, cache_dir=c)
    assert again.returncode == 0, again.stderr


# ------------------------------------------------------------------ fuzzing

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

SPEC_PIECES = st.sampled_from(
    ["smooth", "sine", "flat", "profile", "random", ":", ",", "=", "wavelength", "amplitude",
     "phase", "depth", "length", "centre", "circumference", "1e-3", "0", "-1", "nan", "inf",
     "1e309", " ", "\x00", "é", "0.06"]
)  # fmt: skip


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.text(max_size=60), st.lists(SPEC_PIECES, max_size=12).map("".join)))
def test_fuzz_excitation_parser(spec):
    try:
        result = ex.parse(spec)
    except ex.ExcitationError as exc:
        assert "\n" not in str(exc).strip() or len(str(exc)) < 2000
        return
    values = np.asarray(result(np.linspace(-5.0, 5.0, 101)), dtype=float)
    assert values.shape == (101,) and np.all(np.isfinite(values))


@settings(max_examples=150, deadline=None)
@given(st.one_of(st.binary(max_size=400),
                 st.lists(st.lists(st.sampled_from(["0", "1", "2.5", "-1", "x", "nan", "1e9",
                                                    "", " ", "#", "z_r"]),
                                   max_size=4), max_size=8)
                 .map(lambda rows: "\n".join(",".join(r) for r in rows).encode())))  # fmt: skip
def test_fuzz_profile_reader(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("fuzz") / "p.csv"
    path.write_bytes(data)
    try:
        profile = ex.Profile.from_csv(path)
    except ex.ExcitationError as exc:
        assert str(path) in str(exc)
        return
    assert len(profile.x) >= 2 and all(np.isfinite(profile.x)) and all(np.isfinite(profile.z))
    assert all(np.diff(profile.x) > 0)


def test_fmu_output_checked_before_any_work(script, tmp_path, cheap_file):
    # A directory as -o gets the default file name inside it, as cp does.
    out_dir = tmp_path / "fmus"
    out_dir.mkdir()
    proc = run(script, "fmu", "--green", str(cheap_file), "-o", str(out_dir), "-q",
               cwd=tmp_path, cache_dir=tmp_path / "c")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (out_dir / "WheelRailTrack.fmu").is_file()
    # A missing directory is refused at once, without computing the default matrix.
    proc = run(script, "fmu", "-o", str(tmp_path / "missing" / "x.fmu"),
               cwd=tmp_path, cache_dir=tmp_path / "c2")  # fmt: skip
    assert "no such directory" in error_line(proc)
    assert not (tmp_path / "c2").exists() or not any((tmp_path / "c2").glob("green-*.wrgm"))
    # --memory belongs to the cached matrix, not to a given file.
    proc = run(script, "fmu", "--green", str(cheap_file), "--memory", "0.02", "-o",
               str(out_dir), cwd=tmp_path, cache_dir=tmp_path / "c")  # fmt: skip
    assert "--memory" in error_line(proc)
