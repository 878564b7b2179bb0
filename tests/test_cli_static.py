"""`wheelrail static`: bad input is refused before any computation, batch mode rows, strict
JSON with warnings. The cheap tests replace the solver by a spy that fails when called:
the checks must come first. The full runs are `slow` (one compilation each)."""

import json

import pytest

from wheelrail_jax.cli import _static, main
from tests.conftest import shared_file


@pytest.fixture
def no_solve(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("computed before checking")

    monkeypatch.setattr(_static, "solve_case", refuse)
    monkeypatch.setattr(_static, "build_case", refuse)


@pytest.mark.parametrize("bad, message", [
    (["--creepages", "nan", "0", "0"], "--creepages must be finite"),
    (["--shift", "inf"], "--shift must be finite"),
    (["--plot", "/no/such/folder/p.png"], "--plot /no/such/folder/p.png: folder"),
    (["--output", "r.jsonl"], "--output is for batch mode"),
    (["--height", "1.5"], "--height is the wheelset centre height"),
])
def test_refused_before_work(no_solve, capsys, bad, message):
    args = ["static", "--no-cache", *bad]
    if "--height" not in bad:
        args += ["--vertical-load", "10000"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_profile_files_kind_and_existence(capsys, tmp_path):
    wheel_file = shared_file("data/profiles/MBench_S1002_v3.prw")
    assert main(["static", "--no-cache", "--vertical-load", "1e4", "--rail",
                 str(wheel_file)]) == 2
    assert "is a wheel profile (header type = 1" in capsys.readouterr().err
    assert main(["static", "--no-cache", "--vertical-load", "1e4", "--wheel",
                 str(tmp_path / "missing.prw")]) == 2
    err = capsys.readouterr().err
    assert "profile file not found" in err and "unknown" not in err


def test_negative_exponent_creepages_reach_the_solver(monkeypatch, capsys):
    seen = {}

    class Stop(Exception):
        pass

    def spy(args, geometry, track, model):
        seen["creepages"] = args.creepages
        raise Stop

    monkeypatch.setattr(_static, "build_case", lambda args: (None, None, None))
    monkeypatch.setattr(_static, "solve_case", spy)
    with pytest.raises(Stop):
        main(["static", "--no-cache", "--vertical-load", "10000", "--creepages",
              "-1.9e-10", "-0.000745", "-0.0206"])
    assert seen["creepages"] == [-1.9e-10, -0.000745, -0.0206]


def test_batch_rows_are_checked(monkeypatch, tmp_path):
    solved = []

    def fake_solve(case, geometry, track, model):
        solved.append(case)
        raise ValueError("stop here")  # reported as this row's error

    monkeypatch.setattr(_static, "build_case", lambda args: (None, None, None))
    monkeypatch.setattr(_static, "solve_case", fake_solve)
    src = tmp_path / "cases.jsonl"
    src.write_text("\n".join([
        json.dumps({"shift_m": 0.001, "vertical_load_N": 1e4, "id": "a"}),
        json.dumps({"shift_mm": 1.0}),
        json.dumps({"height_m": 0.46, "vertical_load_N": 1e4}),
        json.dumps({"xi": 1e-3, "eta": 0.0}),
        json.dumps({"shift_m": 0.2}),
        json.dumps({"shift_m": "nan"}),
    ]) + "\n")
    out = tmp_path / "results.jsonl"
    assert main(["static", "--no-cache", "--method", "hertz", "--vertical-load", "2e4",
                 "--input", str(src), "--output", str(out)]) == 1
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["line"] for r in rows] == [1, 2, 3, 4, 5, 6]
    assert rows[0]["id"] == "a" and "stop here" in rows[0]["error"]
    assert "'shift_mm': unknown key (did you mean 'shift_m'?)" in rows[1]["error"]
    assert "one of the keys" in rows[2]["error"]
    assert "'phi_per_m': missing" in rows[3]["error"]
    assert "shift_m" in rows[4]["error"] and "0.05" in rows[4]["error"]
    assert "'shift_m': not a finite number" in rows[5]["error"]
    assert len(solved) == 1 and solved[0].shift == 0.001 and solved[0].vertical_load == 1e4
    assert solved[0].height is None and solved[0].creepages is None
    assert main(["static", "--input", str(src), "--output", str(tmp_path / "r.csv")]) == 2


@pytest.mark.slow
def test_batch_hertz_flags_an_implausible_height(tmp_path):
    """Two real cases, one compilation each: a load case without warnings and a height that
    presses the wheels ~20 mm into the rails, flagged (the issue's 352 MN case)."""
    src = tmp_path / "cases.jsonl"
    src.write_text(json.dumps({"vertical_load_N": 1e4, "id": "load"}) + "\n"
                   + json.dumps({"height_m": 0.44, "id": "deep"}) + "\n")
    out = tmp_path / "results.jsonl"
    main(["static", "--no-cache", "--method", "hertz", "--input", str(src), "--output",
          str(out)])
    load, deep = [json.loads(line) for line in out.read_text().splitlines()]
    assert load["wheelset"]["converged"] and load["warnings"] == []
    assert sum(c["normal_force_N"] for c in load["contacts"]) == pytest.approx(2e4, rel=0.05)
    assert any("plausible limit" in w for w in deep["warnings"])
    assert any("plausible limit" in w for c in deep["contacts"] for w in c["warnings"])


def test_cli_choices_are_the_library_enums():
    """The JAX-free option lists of the commands hold exactly the values of the library's
    choice enums (a new method or creep law must appear in `--help`)."""
    from wheelrail_jax.cli import _options
    from wheelrail_jax.contact import CreepLaw, KPQuadrature, KPScaling, Method

    for listed, enum in ((_options.METHODS, Method), (_options.CREEP_LAWS, CreepLaw),
                         (_options.KP_SCALINGS, KPScaling),
                         (_options.KP_QUADRATURES, KPQuadrature)):
        assert set(listed) == {member.value for member in enum}
