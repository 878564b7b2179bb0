"""`wheelrail creep`: batch creep forces from JSON lines or CSV, with per-line errors."""

import csv
import math
import json
import sys
import types

import numpy as np
import pytest

from wheelrail_jax.cli import main
from wheelrail_jax.cli import _creep
from wheelrail_jax.tangential import kalker_linear, polach

CASE = {"a_m": 6.304e-3, "b_m": 12.61e-3, "normal_force_N": 106.7e3, "xi": 2.8e-3,
        "eta": -1e-3, "phi_per_m": 0.2, "mu": 0.33, "shear_modulus_Pa": 82e9,
        "poisson_ratio": 0.28}


def write_jsonl(path, lines):
    path.write_text("".join((line if isinstance(line, str) else json.dumps(line)) + "\n"
                            for line in lines))
    return path


def expected_polach(case):
    return [float(v) for v in polach(case["a_m"], case["b_m"], case["normal_force_N"],
                                     case["xi"], case["eta"], case["phi_per_m"], case["mu"],
                                     case["shear_modulus_Pa"], case["poisson_ratio"])]


def test_polach_good_and_bad_lines(tmp_path, capsys):
    second = dict(CASE, xi=-1e-4, id="second")
    lines = [CASE, dict(CASE, a_m=-1.0), "", dict(CASE, mu=None), "{not json",
             {k: v for k, v in CASE.items() if k != "eta"}, second, [1, 2]]
    src = write_jsonl(tmp_path / "cases.jsonl", lines)
    out = tmp_path / "results.jsonl"
    code = main(["creep", "--model", "polach", "--input", str(src), "--output", str(out)])
    assert code == 1
    results = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["line"] for r in results] == [1, 2, 4, 5, 6, 7, 8]
    np.testing.assert_allclose([results[0][k] for k in ("fx_N", "fy_N", "mz_Nm")],
                               expected_polach(CASE), rtol=1e-12)
    np.testing.assert_allclose([results[5][k] for k in ("fx_N", "fy_N", "mz_Nm")],
                               expected_polach(second), rtol=1e-12)
    assert results[5]["id"] == "second"
    assert results[0]["f_over_mu_n"] < 1 and results[0]["mu_used"] == 0.33
    errors = {r["line"]: r["error"] for r in results if "error" in r}
    assert "line 2" in errors[2] and "'a_m'" in errors[2] and "> 0" in errors[2]
    assert "'mu'" in errors[4] and "not a number" in errors[4]
    assert "invalid JSON" in errors[5]
    assert "'eta'" in errors[6] and "missing" in errors[6]
    assert "JSON object" in errors[8]
    stderr = capsys.readouterr().err
    assert "line 2: key 'a_m'" in stderr and "line 6: key 'eta': missing" in stderr


def test_linear_model_csv_in_and_out(tmp_path):
    src = tmp_path / "cases.csv"
    rows = [CASE, dict(CASE, eta=0.0, phi_per_m=1.0), dict(CASE, poisson_ratio=0.7)]
    with src.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(CASE))
        writer.writeheader()
        writer.writerows(rows)
    out = tmp_path / "results.csv"
    assert main(["creep", "--model", "linear", "--input", str(src), "--output", str(out)]) == 1
    with out.open() as stream:
        results = list(csv.DictReader(stream))
    assert [r["line"] for r in results] == ["2", "3", "4"]
    for row, case in zip(results[:2], rows[:2]):
        expected = kalker_linear(case["a_m"], case["b_m"], case["xi"], case["eta"],
                                 case["phi_per_m"], case["shear_modulus_Pa"],
                                 case["poisson_ratio"])
        np.testing.assert_allclose([float(row[k]) for k in ("fx_N", "fy_N", "mz_Nm")],
                                   [float(v) for v in expected], rtol=1e-12)
        assert row["error"] == ""
    assert "line 4: key 'poisson_ratio'" in results[2]["error"]


def test_polach_2005_options_and_all_good_exit_code(tmp_path):
    cases = [dict(CASE, k_a=0.54, k_s=0.16, friction_ratio=0.38,
                  friction_decay_s_per_m=0.7, speed_m_per_s=10.0), CASE]
    src = write_jsonl(tmp_path / "cases.jsonl", cases)
    out = tmp_path / "out.jsonl"
    assert main(["creep", "--input", str(src), "--output", str(out)]) == 0
    reduced, plain = [json.loads(line) for line in out.read_text().splitlines()]
    assert abs(reduced["fx_N"]) < abs(plain["fx_N"]) and reduced["mu_used"] < 0.33
    bad = write_jsonl(tmp_path / "bad.jsonl", [dict(CASE, k_a=0.2, k_s=0.5)])
    assert main(["creep", "--input", str(bad), "--output", str(out)]) == 1
    assert "'k_s'" in json.loads(out.read_text())["error"]


def test_many_lines_are_batched_with_padding(tmp_path, monkeypatch):
    sizes = []
    model = _creep.MODELS["polach"]

    def spy(columns):
        sizes.append(len(columns["xi"]))
        return model.evaluate(columns)

    monkeypatch.setitem(_creep.MODELS, "polach", _creep.CreepModel(
        required=model.required, optional=model.optional, evaluate=spy,
        case_check=model.case_check))
    xi = np.linspace(-5e-3, 5e-3, 300)
    src = write_jsonl(tmp_path / "many.jsonl", [dict(CASE, xi=float(x)) for x in xi])
    out = tmp_path / "many_out.jsonl"
    assert main(["creep", "--input", str(src), "--output", str(out)]) == 0
    assert sizes == [4096]  # one call, padded to a fixed size
    fx = [json.loads(line)["fx_N"] for line in out.read_text().splitlines()]
    np.testing.assert_allclose(fx, polach(CASE["a_m"], CASE["b_m"], CASE["normal_force_N"], xi,
                                          CASE["eta"], CASE["phi_per_m"], CASE["mu"],
                                          CASE["shear_modulus_Pa"], CASE["poisson_ratio"])[0],
                               rtol=1e-12)


def test_models_from_the_rolling_module_are_merged(tmp_path, monkeypatch):
    def evaluate(columns):
        zeros = np.zeros_like(columns["a_m"])
        return {"fx_N": columns["b_neg_m"], "fy_N": zeros, "mz_Nm": zeros}

    fake = types.ModuleType("wheelrail_jax.cli._creep_rolling")
    fake.MODELS = {"echo": {"required": ("a_m", "b_neg_m", "b_pos_m"), "evaluate": evaluate}}
    monkeypatch.setitem(sys.modules, "wheelrail_jax.cli._creep_rolling", fake)
    assert "echo" in _creep.available_models()
    src = write_jsonl(tmp_path / "sdec.jsonl", [{"a_m": 0.005, "b_neg_m": 0.004,
                                                "b_pos_m": 0.006}, {"a_m": 0.005,
                                                                    "b_neg_m": -1,
                                                                    "b_pos_m": 0.006}])
    out = tmp_path / "sdec_out.jsonl"
    assert main(["creep", "--model", "echo", "--input", str(src), "--output", str(out)]) == 1
    first, second = [json.loads(line) for line in out.read_text().splitlines()]
    assert first["fx_N"] == 0.004 and "'b_neg_m'" in second["error"]


def test_file_level_errors(tmp_path, capsys):
    assert main(["creep", "--input", str(tmp_path / "missing.jsonl")]) == 2
    assert "not found" in capsys.readouterr().err
    src = write_jsonl(tmp_path / "cases.txt", [CASE])
    assert main(["creep", "--input", str(src), "--output", str(tmp_path / "o.jsonl")]) == 2
    assert main(["creep", "--input", str(src), "--format", "jsonl",
                 "--output", str(tmp_path / "o.jsonl")]) == 0
    assert main(["creep", "--list-models"]) == 0
    assert "polach" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["creep", "--model", "nonexistent", "--input", str(src)])


# ------------------------------------------------------------------ issue 13: bad input


def test_unknown_key_is_an_error_naming_it(tmp_path, capsys):
    src = write_jsonl(tmp_path / "c.jsonl", [dict(CASE, speed_mps=10.0), CASE])
    out = tmp_path / "o.jsonl"
    assert main(["creep", "--input", str(src), "--output", str(out)]) == 1
    bad, good = [json.loads(line) for line in out.read_text().splitlines()]
    assert "'speed_mps': unknown key" in bad["error"] and "speed_m_per_s" in bad["error"]
    assert "fx_N" not in bad and "error" not in good
    assert "speed_mps" in capsys.readouterr().err


def test_unknown_csv_column_is_refused_before_work(tmp_path, capsys):
    src = tmp_path / "c.csv"
    src.write_text(",".join(list(CASE) + ["mu_typo"]) + "\n"
                   + ",".join(str(v) for v in CASE.values()) + ",1\n")
    out = tmp_path / "o.csv"
    assert main(["creep", "--input", str(src), "--output", str(out)]) == 2
    assert "'mu_typo': unknown key" in capsys.readouterr().err
    assert not out.exists() and not (tmp_path / "o.csv.partial").exists()


def test_huge_creepage_gives_the_saturated_force(tmp_path):
    cases = [dict(CASE, xi=1e300, eta=0.0, phi_per_m=0.0), dict(CASE, xi=-1e300),
             dict(CASE, eta=1e300, xi=0.0, phi_per_m=1e300), dict(CASE, xi=1e300, eta=1e300)]
    src = write_jsonl(tmp_path / "c.jsonl", cases)
    out = tmp_path / "o.jsonl"
    assert main(["creep", "--model", "polach", "--input", str(src), "--output", str(out)]) == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    limit = CASE["mu"] * CASE["normal_force_N"]
    # Full sliding: |F| = mu N, opposite to the creepage (force on the wheel).
    assert rows[0]["fx_N"] == pytest.approx(-limit, rel=1e-12) and rows[0]["fy_N"] == 0.0
    assert rows[1]["fx_N"] == pytest.approx(limit, rel=1e-3)
    for row in rows:
        assert math.hypot(row["fx_N"], row["fy_N"]) <= limit * (1 + 1e-12)
        assert 0.99 < row["f_over_mu_n"] <= 1 + 1e-12
    assert rows[3]["fx_N"] == pytest.approx(rows[3]["fy_N"], rel=1e-12)


def test_non_finite_model_result_marks_the_row_failed(tmp_path, monkeypatch):
    def evaluate(columns):
        fx = np.where(columns["a_m"] > 0.5, np.nan, columns["a_m"])
        return {"fx_N": fx, "fy_N": np.zeros_like(fx), "mz_Nm": np.zeros_like(fx)}

    monkeypatch.setitem(_creep.MODELS, "nanny", _creep.CreepModel(required=("a_m",),
                                                                   evaluate=evaluate))
    src = write_jsonl(tmp_path / "c.jsonl", [{"a_m": 0.1}, {"a_m": 0.9}])
    for suffix in ("jsonl", "csv"):
        out = tmp_path / f"o.{suffix}"
        assert main(["creep", "--model", "nanny", "--input", str(src), "--output",
                     str(out)]) == 1
    with (tmp_path / "o.csv").open() as stream:
        cells = list(csv.DictReader(stream))
    assert cells[0]["fx_N"] == "0.1" and cells[1]["fx_N"] == ""
    assert "non-finite" in cells[1]["error"]
    good, bad = [json.loads(line) for line in (tmp_path / "o.jsonl").read_text().splitlines()]
    assert good["fx_N"] == 0.1 and bad["fx_N"] is None and "non-finite" in bad["error"]
    assert "NaN" not in (tmp_path / "o.jsonl").read_text()


def test_output_checked_before_work_and_missing_input(tmp_path, monkeypatch, capsys):
    calls = []
    model = _creep.MODELS["polach"]
    monkeypatch.setitem(_creep.MODELS, "polach", _creep.CreepModel(
        required=model.required, optional=model.optional,
        evaluate=lambda c: calls.append(1) or model.evaluate(c)))
    src = write_jsonl(tmp_path / "c.jsonl", [CASE])
    assert main(["creep", "--input", str(src), "--output",
                 str(tmp_path / "no" / "o.jsonl")]) == 2
    assert "does not exist" in capsys.readouterr().err and not calls
    assert main(["creep", "--input", str(src), "--output", str(src)]) == 2
    assert "is the input" in capsys.readouterr().err
    assert main(["creep", "--input", str(tmp_path / "none.jsonl")]) == 2
    assert "input file not found" in capsys.readouterr().err


def test_adversarial_json_lines_give_row_errors(tmp_path):
    lines = ['{"a_m": ' + "9" * 5000 + "}", "[" * 100000 + "]" * 100000,
             json.dumps(dict(CASE, xi="1e400")), json.dumps(dict(CASE, xi=True)),
             '{"a_m": NaN}', json.dumps(dict(CASE, mu=[1])), "\x00\x01garbage"]
    src = write_jsonl(tmp_path / "c.jsonl", lines)
    out = tmp_path / "o.jsonl"
    assert main(["creep", "--input", str(src), "--output", str(out)]) == 1
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(rows) == len(lines) and all("error" in r for r in rows)


def test_streams_in_chunks_and_ctrl_c_keeps_finished_rows(tmp_path, monkeypatch, capsys):
    model = _creep.MODELS["polach"]
    sizes = []

    def evaluate(columns):
        sizes.append(len(columns["xi"]))
        if len(sizes) == 3:
            raise KeyboardInterrupt
        return model.evaluate(columns)

    monkeypatch.setitem(_creep.MODELS, "polach", _creep.CreepModel(
        required=model.required, optional=model.optional, evaluate=evaluate,
        outputs=model.outputs))
    rows = 2 * 4096 + 10
    src = write_jsonl(tmp_path / "c.jsonl", [dict(CASE, id=i) for i in range(rows)])
    out = tmp_path / "o.jsonl"
    assert main(["creep", "--input", str(src), "--output", str(out)]) == 130
    assert sizes == [4096, 4096, 16]
    assert not out.exists()
    kept = (tmp_path / "o.jsonl.partial").read_text().splitlines()
    assert len(kept) == 2 * 4096 and json.loads(kept[-1])["id"] == 2 * 4096 - 1
    err = capsys.readouterr().err
    assert "8192 finished rows kept" in err and "interrupted" in err and "Traceback" not in err
    # The full run replaces the partial file by the complete one.
    sizes.clear()
    sizes.append(0)  # the third call is now the last chunk's: no interrupt at call 3
    monkeypatch.setitem(_creep.MODELS, "polach", model)
    assert main(["creep", "--input", str(src), "--output", str(out)]) == 0
    assert len(out.read_text().splitlines()) == rows
    assert not (tmp_path / "o.jsonl.partial").exists()


def test_kbtnh_clipped_rows_carry_a_warning(tmp_path):
    pytest.importorskip("wheelrail_jax.cli._creep_rolling")
    case = {"a_m": 5e-3, "b_neg_m": 5e-3, "b_pos_m": 5e-3, "normal_force_N": 5e4,
            "xi": 1e-3, "eta": 0.0, "phi_per_m": 0.0, "mu": 0.3, "shear_modulus_Pa": 8e10}
    far = dict(case, a_m=1e-3, b_neg_m=2e-2, b_pos_m=2e-2)  # g = 0.05, off the table
    src = write_jsonl(tmp_path / "k.jsonl", [case, far])
    out = tmp_path / "k.jsonl.out"
    code = main(["creep", "--model", "kbtnh", "--input", str(src), "--output", str(out),
                 "--format", "jsonl"])
    assert code == 0
    inside, outside = [json.loads(line) for line in out.read_text().splitlines()]
    assert "warnings" not in inside and outside["clipped"] == 1.0
    assert any("kbtnh_clipped" in w for w in outside["warnings"])
