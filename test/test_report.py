"""``wheelrail report``: the quick subset against the committed validation report.

One ``wheelrail report --quick`` run (through ``cli.main``, ~10-20 s: the frequency-domain
figures, the real Green functions, the harmonic model and one steady-state run on a cheap
Green matrix, cached in a module temporary directory) is checked against
``docs/validation/validation.json``, which the full report wrote: every quick value
is computed exactly as in the full report, so they must agree to round-off.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import pytest

from wheelrail_ros import cli
from wheelrail_ros import report as rp

COMMITTED = Path(__file__).parents[1] / "docs" / "validation" / "validation.json"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
QUICK_FIGURES = (
    "fig02_receptance.png",
    "fig03_accelerance.png",
    "fig04_pad_stiffness.png",
    "fig05_pad_damping.png",
    "fig07_attenuation_ratio.png",
    "fig08_decay.png",
    "fig09_green_mid_span.png",
    "fig10_green_above_sleeper.png",
    "fig11_green_7_bays_mid_span.png",
    "fig12_green_7_bays_above_sleeper.png",
    "fig13_green_sleeper.png",
    "fig14_harmonic_receptances.png",
    "fig15_harmonic_displacements.png",
    "fig16_harmonic_force_elastic.png",
    "fig17_harmonic_force_rigid.png",
    "fig18_harmonic_force_inhibitive_pad.png",
    "check_steady_state_cheap.png",
)
FULL_ONLY_FIGURES = tuple(
    f"fig{n:02d}" for n in (6, *range(19, 32))
)  # Fig. 6 (40-sleeper track) and the time domain
RTOL = 1e-12  # the bar: behaviour unchanged, bit for bit up to round-off


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    cache = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("WHEELRAIL_CACHE_DIR", str(cache))
        code, stdout, stderr = _run(["report", "--quick", "--quiet", "-o", str(out)])
    return {"dir": out, "code": code, "stdout": stdout, "stderr": stderr}


@pytest.fixture(scope="module")
def committed():
    return rp.load_values(COMMITTED)


def test_cli_quick_exits_0_and_lists_every_figure(quick):
    assert quick["code"] == 0, quick["stderr"]
    lines = quick["stdout"].splitlines()
    wrote = [line.removeprefix("wrote ") for line in lines if line.startswith("wrote ")]
    assert [Path(p).name for p in wrote] == [*QUICK_FIGURES, "validation.md", "validation.json"]
    assert lines[-1].startswith("report (quick): 17 figures,") and lines[-1].endswith(" s")
    assert quick["stderr"] == ""  # --quiet: no bar


def test_quick_figures_are_pngs(quick):
    names = sorted(p.name for p in quick["dir"].glob("*.png"))
    assert names == sorted(QUICK_FIGURES)
    for name in QUICK_FIGURES:
        data = (quick["dir"] / name).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 5000, name


def test_quick_values_match_the_committed_report(quick, committed):
    values = rp.load_values(quick["dir"] / "validation.json")
    assert len(values) > 50
    missing = sorted(set(values) - set(committed))
    assert not missing, f"quick values not in the committed report: {missing}"
    for key, entry in values.items():
        ref = committed[key]
        for field in ("label", "figure", "kind", "unit", "paper", "note"):
            assert entry[field] == ref[field], (key, field)
        assert math.isclose(entry["ours"], ref["ours"], rel_tol=RTOL, abs_tol=1e-300), (
            key,
            entry["ours"],
            ref["ours"],
        )
    # the frequency-domain and Green-function groups are all there
    for prefix in ("receptance.", "decay_rate.", "green.peak.", "harmonic.", "check."):
        assert any(k.startswith(prefix) for k in values), prefix


def test_committed_report_is_complete(committed):
    kinds = {e["kind"] for e in committed.values()}
    assert kinds == {"quoted", "held_back", "ours"}
    for key, e in committed.items():
        assert math.isfinite(e["ours"]), key
        if e["kind"] == "quoted":
            assert e["paper"] is not None
            assert math.isclose(e["relative_difference"], (e["ours"] - e["paper"]) / e["paper"])
        else:
            assert e["paper"] is None and e["relative_difference"] is None, key
    held = [k for k, e in committed.items() if e["kind"] == "held_back"]
    for prefix in ("steady.rms.36", "steady.rms.48", "steady.rms.60", "corrugation.50_60mm",
                   "flat.fig28", "flat.fig29", "flat.fig30", "flat.fig31"):  # fmt: skip
        assert any(k.startswith(prefix) for k in held), prefix
    pngs = {p.name[:5] for p in COMMITTED.parent.glob("*.png")}
    assert set(FULL_ONLY_FIGURES) <= pngs
    assert sum(p.stat().st_size for p in COMMITTED.parent.glob("*.png")) < 3e6


@pytest.mark.parametrize(
    ("key", "tol"),
    [
        ("receptance.pinned_pinned_1.mid_span", 0.005),
        ("receptance.anti_resonance_1120.above_sleeper", 0.005),
        ("receptance.pinned_pinned_2.mid_span", 0.005),
        ("receptance.pinned_pinned_3.mid_span", 0.005),
        ("decay_rate.95hz", 0.01),
        ("decay_rate.550hz", 0.01),
        ("decay_rate.1075hz", 0.01),
        ("green.peak.mid_span", 0.01),
        ("green.peak.above_sleeper", 0.01),
        ("green.peak.x2.1_xi-2.1", 0.03),
        ("green.peak.x2.4_xi-1.8", 0.01),
        ("green.peak.sleeper", 0.01),
        ("steady.rms.24.elastic", 0.02),
        ("flat.fig27.peak", 0.01),
    ],
)
def test_sharp_paper_values_agree(committed, key, tol):
    assert abs(committed[key]["relative_difference"]) < tol


def test_quick_markdown(quick):
    text = (quick["dir"] / "validation.md").read_text()
    assert "| quantity | figure | paper | ours | unit | difference | note |" in text
    assert "![fig02_receptance](fig02_receptance.png)" in text
    assert "band limit 2872 Hz" in text and "wall time" in text


def test_docs_markdown_links_the_committed_figures():
    text = (COMMITTED.parents[1] / "validation.md").read_text()
    for p in COMMITTED.parent.glob("*.png"):
        assert f"(validation/{p.name})" in text, p.name


def test_output_that_is_a_file_is_one_error_line(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    code, stdout, stderr = _run(["report", "--quick", "-o", str(target)])
    assert code == 2 and stdout == ""
    assert stderr.startswith("wheelrail: error: ") and stderr.count("\n") == 1
    assert "not a directory" in stderr


def test_generate_report_result_fields(quick):
    data = json.loads((quick["dir"] / "validation.json").read_text())
    assert data["format"] == "wheelrail_ros/validation" and data["quick"] is True
    assert data["elapsed_s"] > 0


def test_plotted_lines_keep_their_envelope():
    import numpy as np
    from matplotlib.figure import Figure

    from wheelrail_ros.report import core

    t = np.linspace(0.0, 1.0, 30001)
    y = np.sin(2 * np.pi * 400 * t) + (t > 0.5) * np.exp(-((t - 0.5) / 1e-4) ** 2) * 5.0
    fig = Figure()
    ax = fig.subplots()
    (line,) = ax.plot(t, y)
    (short,) = ax.plot(t[:100], y[:100])
    (dots,) = ax.plot(t, y, "o")
    for ln in (line, short, dots):
        core.envelope(ln)
    xs, ys = line.get_data()
    assert xs.size <= 2 * core.PLOT_BUCKETS + 2 and xs.size < t.size
    # Every bucket's extremes, the narrow peak among them, the ends and the order kept.
    assert ys.max() == y.max() and ys.min() == y.min()
    assert xs[0] == t[0] and xs[-1] == t[-1] and np.all(np.diff(xs) > 0)
    assert set(xs) <= set(t)
    # Short lines and markers are drawn as given.
    assert short.get_xdata().size == 100 and dots.get_xdata().size == t.size
