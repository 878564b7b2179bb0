"""The shared CLI output layer: strict JSON, output-path checks, streamed rows that are
never left truncated under their final name, SIGTERM as an interrupt, negative numbers in
exponent notation as option values."""

import json
import math
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from wheelrail_jax.cli import build_parser
from wheelrail_jax.cli._output import (
    FloatFriendlyParser,
    RowStream,
    Terminated,
    check_output_path,
    dumps_row,
    dumps_strict,
)


def test_dumps_strict_replaces_non_finite_numbers_with_null_and_a_warning():
    document = {"wheelset": {"z_m": float("nan")},
                "contacts": [{"fx_N": np.float64("inf"), "ok": 1.5, "v": np.array([1.0, -np.inf])}]}
    text = dumps_strict(document, indent=1)
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict {c}"))
    assert back["wheelset"]["z_m"] is None and back["contacts"][0]["fx_N"] is None
    assert back["contacts"][0]["ok"] == 1.5 and back["contacts"][0]["v"] == [1.0, None]
    assert any("wheelset.z_m" in w for w in back["warnings"])
    assert any("contacts[0].fx_N" in w for w in back["warnings"])
    assert any("contacts[0].v[1]" in w for w in back["warnings"])


def test_dumps_row_marks_a_non_finite_row_failed():
    assert json.loads(dumps_row({"line": 1, "fx_N": 2.0})) == {"line": 1, "fx_N": 2.0}
    row = json.loads(dumps_row({"line": 3, "fx_N": math.nan}))
    assert row["fx_N"] is None and "fx_N" in row["error"]


def test_check_output_path(tmp_path):
    assert check_output_path("-") is None
    assert check_output_path(tmp_path / "ok.json") == tmp_path / "ok.json"
    with pytest.raises(ValueError, match="--plot .*does not exist"):
        check_output_path(tmp_path / "missing" / "p.png", "--plot")
    with pytest.raises(ValueError, match="is a folder"):
        check_output_path(tmp_path)
    if os.geteuid() != 0:  # root writes anywhere
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        with pytest.raises(ValueError, match="not writable"):
            check_output_path(locked / "x.json")


def test_row_stream_renames_only_when_complete(tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    with RowStream(out, "jsonl") as stream:
        stream.write([{"line": 1, "x": 1.0}])
        assert not out.exists() and (tmp_path / "r.jsonl.partial").exists()
        stream.write([{"line": 2, "x": 2.0}])
    assert [json.loads(s)["line"] for s in out.read_text().splitlines()] == [1, 2]
    assert not (tmp_path / "r.jsonl.partial").exists()

    out2 = tmp_path / "r2.csv"
    with pytest.raises(KeyboardInterrupt):
        with RowStream(out2, "csv", fields=["line", "x"], command="creep") as stream:
            stream.write([{"line": 1, "x": 1.0}, {"line": 2, "x": math.inf}])
            raise KeyboardInterrupt
    assert not out2.exists()
    partial = (tmp_path / "r2.csv.partial").read_text().splitlines()
    assert partial[0] == "line,x,error" and partial[1] == "1,1.0,"
    assert partial[2].startswith("2,,non-finite result (x)")
    err = capsys.readouterr().err
    assert "interrupted; 2 finished rows kept in" in err and "incomplete" in err


def test_sigterm_stops_a_stream_at_its_next_batch(tmp_path, capsys):
    before = signal.getsignal(signal.SIGTERM)
    out = tmp_path / "r.jsonl"
    with pytest.raises(Terminated) as caught:
        with RowStream(out, "jsonl", command="creep") as stream:
            stream.write([{"line": 1}])
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(1000):  # the handler runs between bytecodes
                pass
            stream.write([{"line": 2}])
    assert caught.value.exit_status == 143
    assert signal.getsignal(signal.SIGTERM) is before
    assert (tmp_path / "r.jsonl.partial").read_text() == '{"line": 1}\n' and not out.exists()
    assert "1 finished rows kept" in capsys.readouterr().err


def test_ctrl_c_stops_a_stream_at_its_next_batch(tmp_path):
    out = tmp_path / "r.jsonl"
    before = signal.getsignal(signal.SIGINT)  # SIG_IGN where the suite runs in the background
    with pytest.raises(KeyboardInterrupt) as caught:
        with RowStream(out, "jsonl") as stream:
            stream.write([{"line": 1}])
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):
                pass
            stream.write([{"line": 2}])
    assert not isinstance(caught.value, Terminated)
    assert (tmp_path / "r.jsonl.partial").read_text() == '{"line": 1}\n'
    assert signal.getsignal(signal.SIGINT) is before


def test_sigterm_outside_a_stream_terminates_at_once(tmp_path):
    code = ("import os, signal, time\nfrom wheelrail_jax.cli._output import RowStream\n"
            f"with RowStream({str(tmp_path / 'o.jsonl')!r}, 'jsonl') as out:\n"
            "    out.write([{'line': 1}])\n"
            "os.kill(os.getpid(), signal.SIGTERM)\ntime.sleep(5)\nprint('not reached')\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == -signal.SIGTERM and "not reached" not in result.stdout


@pytest.mark.parametrize("text", ["-1.9e-10", "-0.000745", "-.5", "-1.", "-1E+3", "-2e5",
                                  "-inf", "-NaN", "-7"])
def test_negative_numbers_in_any_notation_are_option_values(text):
    parser = FloatFriendlyParser()
    parser.add_argument("--creepages", type=float, nargs=3)
    parser.add_argument("--shift", type=float)
    args = parser.parse_args(["--creepages", text, "0", text, "--shift", text])
    assert args.creepages[0] == args.shift or math.isnan(args.shift)


def test_every_subcommand_parses_negative_exponents():
    parser = build_parser()
    args = parser.parse_args(["static", "--vertical-load", "1e4", "--creepages", "-1.9e-10",
                              "-0.000745", "-0.0206", "--shift", "-2.5e-3", "--no-cache"])
    assert args.creepages == [-1.9e-10, -0.000745, -0.0206] and args.shift == -2.5e-3
    assert args.no_cache
    args = parser.parse_args(["geometry", "--shift-min", "-1e-2", "--shift-max", "5E-3"])
    assert args.shift_min == -0.01


def test_help_imports_no_jax():
    code = ("import sys\nfrom wheelrail_jax.cli import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "assert 'jax' not in sys.modules, 'the parser imported jax'\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "static" in result.stdout and "creep" in result.stdout
