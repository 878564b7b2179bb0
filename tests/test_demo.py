"""`wheelrail demo --quick`: the report and plots exist, carry every section and finite
numbers, and the physics in them passes independent checks (Hertz closed form,
antisymmetric delta r, gradient vs finite difference, saturation of the creep curves)."""

import math
import re

import numpy as np
import pytest

from wheelrail_jax import demo as demo_module
from wheelrail_jax.cli import main
from wheelrail_jax.report import Report

SECTIONS = (
    "## 1. Profiles",
    "## 2. Rigid contact geometry and equivalent conicity",
    "## 3. Static normal contact at the paper's loads",
    "## 4. Creep-force curves",
    "## 5. Differentiability: a gradient by jax.grad",
    "## 6. A wheelset simulation",
    "## 7. Timings of the Hertzian path",
    "## Summary",
)
PLOTS = ("profiles.png", "rigid_geometry.png", "patches.png", "creep_curves.png")


# With tests/test_simulate.py on one worker: the quick demo's simulation uses the same
# compiled chunk function (`--dist loadgroup`).
pytestmark = pytest.mark.xdist_group("wheelset-simulation")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    code = main(["demo", "--output", str(out), "--quick"])
    return out, code, (out / "report.md").read_text(encoding="utf-8")


def _section(text, heading):
    start = text.index(heading)
    end = text.find("\n## ", start + len(heading))
    return text[start:end if end > 0 else None]


def _rows(section):
    """Table rows (lists of cells) of a Markdown section, header and rule removed."""
    rows = [line.strip("|").split("|") for line in section.splitlines() if line.startswith("|")]
    return [[c.strip() for c in r] for r in rows[2:]]


def test_report_and_plots_exist(demo):
    out, code, text = demo
    assert code == 0
    for name in PLOTS:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name
        assert f"({name})" in text
    for heading in SECTIONS:
        assert heading in text
    assert "Not available" not in text
    assert "all sections completed" in text
    for token in ("nan", "inf"):
        assert not re.search(rf"\b{token}\b", text), token


def test_rigid_geometry_table(demo):
    _, _, text = demo
    section = _section(text, SECTIONS[1])
    rows = {float(r[0]): r for r in _rows(section)}
    assert set(rows) == {float(s) for s in range(-10, 11, 2)}
    assert all(r[-1] == "yes" for r in rows.values())
    # delta r is odd in the shift (the track and wheelset are symmetric), positive to the left.
    for s in (2, 4, 6, 8, 10):
        assert float(rows[s][5]) == pytest.approx(-float(rows[-s][5]), abs=2e-3)
        assert float(rows[s][5]) > 0
    conicity = float(re.search(r"tan\(gamma_e\) = \*\*([0-9.]+)\*\*", section).group(1))
    # Near the centre delta r ~ 2 gamma y: the conicity lies within the range of the secants.
    assert 0.05 < conicity < 0.5
    assert conicity == pytest.approx(float(rows[2][5]) / (2 * 2.0), rel=0.6)


def test_hertz_table_matches_closed_form(demo):
    _, _, text = demo
    section = _section(text, SECTIONS[2])
    hertz = [r for r in _rows(section) if r[1] == "Hertz"]
    assert [float(r[0].split()[0]) for r in hertz] == [5440.0, 10301.0, 23985.0]
    for r in hertz:
        load, n, fz, a, b, pmax = (float(r[0].split()[0]), float(r[3]), float(r[4]),
                                   float(r[5]) * 1e-3, float(r[6]) * 1e-3, float(r[9]) * 1e6)
        assert fz == pytest.approx(load, abs=0.1)  # the load equilibrium
        assert load < n < load * 1.01  # N cos(contact angle ~ 3 deg) + creep parts = F_z
        # p0 = 3 N / (2 pi a b), independent of how a and b were found (rounded cells).
        assert pmax == pytest.approx(3 * n / (2 * math.pi * a * b), rel=2e-3)
    # Hertz: a, b ~ N^(1/3) and delta ~ N^(2/3) at fixed curvatures.
    lo, hi = hertz[0], hertz[2]
    ratio = float(hi[3]) / float(lo[3])
    assert float(hi[5]) / float(lo[5]) == pytest.approx(ratio ** (1 / 3), rel=2e-3)
    assert float(hi[2]) / float(lo[2]) == pytest.approx(ratio ** (2 / 3), rel=2e-3)


def test_creep_curves_saturate(demo):
    _, _, text = demo
    rows = _rows(_section(text, SECTIONS[3]))
    values = np.array([[float(v) for c in r[1:] for v in c.split("/")] for r in rows])
    assert np.all(np.isfinite(values))
    header = [line for line in _section(text, SECTIONS[3]).splitlines() if line.startswith("|")][0]
    names = [c.strip() for c in header.strip("|").split("|")][1:]
    polach = values[:, 2 * names.index("Polach"):2 * names.index("Polach") + 2]
    linear = values[:, 2 * names.index("Kalker linear"):2 * names.index("Kalker linear") + 2]
    # Polach stays below both the linear theory and the friction limit, and saturates.
    assert np.all(polach <= linear + 1e-3) and np.all(polach <= 1.0 + 1e-3)
    assert np.all(np.diff(polach, axis=0) >= -1e-3)
    assert polach[-1] == pytest.approx([1.0, 1.0], abs=0.01)


def test_gradient_matches_finite_difference(demo):
    _, _, text = demo
    section = _section(text, SECTIONS[4])
    grad = float(re.search(r"by `jax.grad` \| ([-+0-9.e]+) N/m", section).group(1))
    fd = float(re.search(r"central difference \(h = [^)]*\) \| ([-+0-9.e]+) N/m", section).group(1))
    assert grad < 0  # lowering the wheelset (dz < 0) raises the normal force
    assert grad == pytest.approx(fd, rel=1e-4)


def test_simulation_lands_and_carries_the_weight(demo):
    """The wheelset lands after its 0.2 mm fall (free fall: sqrt(2 h / g) = 6.4 ms) and,
    over the second half of the 0.06 s, the vertical contact forces carry m g."""
    out, _, text = demo
    rows = {r[0]: r[1] for r in _rows(_section(text, SECTIONS[5]))}
    landing_ms = float(rows["first contact (landing)"].split()[0])
    fall_ms = 1e3 * math.sqrt(2 * 2e-4 / 9.81)
    assert fall_ms - 5.0 <= landing_ms <= 30.0  # rows every 5 ms; it may bounce first
    ratio = float(rows["mean sum of vertical contact forces / m g, second half"])
    assert ratio == pytest.approx(1.0, abs=0.1)  # still settling after the impacts
    assert (out / "simulation" / "results.csv").is_file()
    assert (out / "simulation" / "summary.json").is_file()


def test_timing_lines(demo):
    _, _, text = demo
    rows = _rows(_section(text, SECTIONS[6]))
    assert rows and "1024" in rows[0][1]
    per_contact = float(rows[0][3])
    assert math.isfinite(per_contact) and per_contact > 0


def test_failed_sections_are_reported(tmp_path, monkeypatch, capsys):
    """A failing core section is written into the report and gives exit code 1; sections
    that depend on it say so; the report still exists."""

    def broken(*args, **kwargs):
        raise FileNotFoundError("profile data missing")

    monkeypatch.setattr(demo_module, "profiles_section", broken)
    monkeypatch.setattr(demo_module, "creep_section", lambda report, *a: report.add("creep ok"))
    monkeypatch.setattr(demo_module, "simulation_section", lambda report, *a: report.add("sim ok"))
    code = main(["demo", "--output", str(tmp_path), "--quick"])
    text = (tmp_path / "report.md").read_text()
    assert code == 1
    assert "**Not available:**" in _section(text, SECTIONS[0])
    assert "profile data missing" in text
    assert "needs the profiles of section 1" in _section(text, SECTIONS[1])
    assert "creep ok" in _section(text, SECTIONS[3])
    assert "needs the static solution" in _section(text, SECTIONS[4])
    assert str(tmp_path / "report.md") in capsys.readouterr().out


def test_report_keeps_finished_sections(tmp_path):
    """Each section is on disk as soon as it is written; a non-core failure is recorded
    without marking the run failed; an interrupt propagates after being recorded."""
    report = Report(tmp_path / "r.md", "title")
    with report.section("one", core=True):
        report.add("first result 1.5")
    assert "first result 1.5" in (tmp_path / "r.md").read_text()
    with report.section("two"):
        raise ValueError("boom")
    assert report.failed == ["two"] and report.core_failed == []
    with pytest.raises(KeyboardInterrupt):
        with report.section("three", core=True):
            raise KeyboardInterrupt
    text = (tmp_path / "r.md").read_text()
    assert "ValueError: boom" in text and "interrupted" in text
    assert report.core_failed == ["three"]
