"""Property-based tests (hypothesis) of the input layers: profile readers, creep rows and
command-line arguments get random and adversarial values; each gives a valid result or a
clean error, never a traceback, a hang or a NaN. The examples are cheap: the creep model
is compiled for the few padded batch sizes once, the CLI cases stop at the solver."""

import json
import math
import string

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from wheelrail_jax.cli import _creep, _static, main
from wheelrail_jax.cli._output import dumps_row, dumps_strict
from wheelrail_jax.profiles import Profile, ProfileError, read_profile

FAST = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

POLACH = _creep.MODELS["polach"]
KEYS = list(POLACH.required) + list(POLACH.optional)

adversarial_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-308, 5e-324, 1e308, -1e308, 1e300, -1e300, 1e-300]),
    st.integers(min_value=-10**30, max_value=10**30),
)
adversarial_values = st.one_of(
    adversarial_numbers,
    st.text(max_size=12), st.none(), st.booleans(),
    st.lists(st.floats(), max_size=2),
    adversarial_numbers.map(repr),  # numbers as CSV text
)


def strict_loads(text):
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))


def check_rows(rows):
    for row in rows:
        strict_loads(dumps_row(row))
        if "error" in row:
            assert isinstance(row["error"], str) and row["error"].startswith("line ")
        else:
            for key in POLACH.outputs:
                assert math.isfinite(row[key]), (key, row)


@FAST
@given(st.lists(st.dictionaries(
    st.one_of(st.sampled_from(KEYS + ["id", "speed_mps", ""]), st.text(max_size=8)),
    adversarial_values, max_size=len(KEYS) + 2), min_size=1, max_size=30))
def test_creep_rows_random_and_adversarial(cases):
    records = [(i + 1, case) for i, case in enumerate(cases)]
    rows = _creep.evaluate_records(records, POLACH)
    assert [r["line"] for r in rows] == [i + 1 for i in range(len(cases))]
    check_rows(rows)


json_lines = st.one_of(
    st.dictionaries(st.sampled_from(KEYS + ["id"]), adversarial_numbers, max_size=4).map(
        lambda case: json.dumps(case)),
    # fragments that would merge into one value, or split into two, if lines were joined
    st.sampled_from(["[1", "2]", "1, 2", '{"a_m": [1', '2]}', '2]}, {"b_m": 1}', '"x', 'y"',
                     "{}", "null", "NaN", '{"a_m": 1} {"b_m": 2}', "\ufeff{}", "   ", ""]),
    st.text(max_size=10),
)


@FAST
@given(st.lists(json_lines, min_size=1, max_size=12))
@example(lines=['{"a_m": [1', '2]}', "{}"])
@example(lines=['{"a_m": [1', '2]}, 0, {}'])  # as many values as if not merged
@example(lines=["{}", "1, 2"])
def test_jsonl_chunks_parse_as_their_lines_one_by_one(tmp_path_factory, lines):
    """The chunked parse of a case file gives, for every line, what `json.loads` of that line
    alone gives (a record, or an error for the line)."""
    path = tmp_path_factory.mktemp("jsonl") / "cases.jsonl"
    text = "\n".join(line.replace("\n", " ").replace("\r", " ") for line in lines)
    path.write_text(text, encoding="utf-8")
    with path.open(encoding="utf-8", newline="") as stream:
        expected = [_creep._parse_line(n, t) for n, t in enumerate(stream, start=1)
                    if not t.isspace()]
    assert list(_creep._read_jsonl(path)) == expected


finite = st.floats(allow_nan=False, allow_infinity=False)


@FAST
@given(st.lists(st.fixed_dictionaries({
    "a_m": st.floats(1e-5, 0.1), "b_m": st.floats(1e-5, 0.1),
    "normal_force_N": st.floats(0.0, 1e7),
    "xi": finite, "eta": finite, "phi_per_m": finite,
    "mu": st.floats(0.0, 1.0), "shear_modulus_Pa": st.floats(1e9, 1e12),
    "poisson_ratio": st.floats(0.0, 0.499),
}), min_size=1, max_size=20))
@example(cases=[{  # eta + phi a overflows: the friction used must still be finite
    "a_m": 0.09375, "b_m": 0.0625, "normal_force_N": 0.0, "xi": 0.0, "eta": 1.65e308,
    "phi_per_m": 1.58e308, "mu": 0.0, "shear_modulus_Pa": 1e9, "poisson_ratio": 0.0}])
def test_polach_any_finite_creepage_gives_a_bounded_force(cases):
    """Valid contacts with any finite creepages (up to 1e308): never an error, never NaN,
    and Polach's force never exceeds mu N (full sliding saturates)."""
    rows = _creep.evaluate_records(list(enumerate(cases, start=1)), POLACH)
    for row, case in zip(rows, cases):
        assert "error" not in row, row
        limit = case["mu"] * case["normal_force_N"]
        assert math.hypot(row["fx_N"], row["fy_N"]) <= limit * (1 + 1e-9) + 1e-300, row


@FAST
@given(st.lists(st.lists(st.one_of(adversarial_numbers.map(repr), st.text(
    alphabet=string.printable, max_size=6)), min_size=1, max_size=len(KEYS) + 1),
    min_size=1, max_size=10))
def test_creep_csv_rows(tmp_path_factory, rows):
    folder = tmp_path_factory.mktemp("csv")
    src = folder / "c.csv"
    header = ",".join(POLACH.required)
    src.write_text(header + "\n" + "\n".join(
        ",".join(cell.replace(",", ";").replace("\n", " ") for cell in row) for row in rows)
        + "\n")
    out = folder / "o.jsonl"
    code = main(["creep", "--input", str(src), "--output", str(out), "--no-cache"])
    assert code in (0, 1)
    check_rows([strict_loads(line) for line in out.read_text().splitlines()])


profile_lines = st.one_of(
    st.sampled_from(["header.begin", "header.end", "spline.begin", "spline.end",
                     "point.begin", "point.end", "type = 0", "type = 1", "type = 7",
                     "units.len.f = 0", "units.len.f = 1000", "mirror.y = 1", "rotate = 1e308",
                     "XYPoints=5", "ColumnDef=X,Y", "ColumnDef=Y,X", "shift.y = nan",
                     "bound.y.min = -1e9", "bound.y.max = 1e9", "", "! comment", "#"]),
    st.tuples(adversarial_numbers, adversarial_numbers).map(lambda p: f"{p[0]!r} {p[1]!r}"),
    st.tuples(st.floats(-80, 80), st.floats(-5, 40)).map(lambda p: f"{p[0]:.6f},{p[1]:.6f}"),
    st.text(max_size=20),
)


@FAST
@given(st.sampled_from([".prw", ".prr", ".whl", ".ban", ".csv", ".txt"]),
       st.sampled_from([None, "wheel", "rail"]), st.lists(profile_lines, max_size=40))
def test_profile_readers_random_files(tmp_path_factory, suffix, kind, lines):
    path = tmp_path_factory.mktemp("prof") / f"p{suffix}"
    path.write_text("\n".join(lines), encoding="utf-8", errors="replace")
    try:
        profile = read_profile(path, kind=kind)
    except ProfileError as err:
        assert str(path) in str(err)
        return
    assert isinstance(profile, Profile) and profile.kind in ("wheel", "rail")
    y, z = profile.knots
    assert np.all(np.isfinite(y)) and np.all(np.isfinite(z)) and np.all(np.diff(y) > 0)


class Stop(Exception):
    pass


number_texts = st.one_of(
    finite.map(repr), finite.map(lambda x: f"{x:g}"), finite.map(lambda x: f"{x:.3e}"),
    st.sampled_from(["nan", "-nan", "inf", "-inf", "1e999", "-1e-400", "abc", "", "--", "-"]),
)
OPTIONS = ["--shift", "--yaw", "--vertical-load", "--speed", "--mu", "--ds", "--epsilon",
           "--dtheta-deg", "--omega", "--poisson-ratio", "--max-half-width"]


@FAST
@given(st.lists(st.tuples(st.sampled_from(OPTIONS), number_texts), max_size=4),
       st.one_of(st.none(), st.lists(number_texts, min_size=3, max_size=3)))
def test_static_arguments_are_checked_before_the_solver(monkeypatch, capsys, options, creep):
    """Any argument list ends in argparse's usage error, one error line (exit 2), or reaches
    the solver with finite, range-checked values."""
    reached = []

    def solver(args, geometry, track, model):
        reached.append(args)
        raise Stop

    monkeypatch.setattr(_static, "build_case", lambda args: (None, None, None))
    monkeypatch.setattr(_static, "solve_case", solver)
    argv = ["static", "--no-cache", "--method", "hertz"]
    if not any(o == "--vertical-load" for o, _ in options):
        argv += ["--vertical-load", "1e4"]
    for option, text in options:
        argv += [option, text]
    if creep is not None:
        argv += ["--creepages", *creep]
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse: not a number
        assert exit_.code == 2
        return
    except Stop:
        args = reached[0]
        for name in ("shift", "yaw", "speed", "vertical_load"):
            assert math.isfinite(getattr(args, name))
        assert abs(args.shift) < 0.05 and 0 < args.vertical_load <= 5e5
        return
    finally:
        err = capsys.readouterr().err
        assert "Traceback" not in err
    assert code == 2 and "error" in err


@FAST
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_printed_floats_are_accepted_as_option_values(x):
    from wheelrail_jax.cli import build_parser

    parser = build_parser()
    for text in (repr(x), f"{x:g}", f"{x:e}", json.dumps(x)):
        args = parser.parse_args(["static", "--shift", text, "--creepages", text, text, text])
        assert args.shift == float(text) and args.creepages == [float(text)] * 3


@FAST
@given(st.recursive(st.one_of(st.floats(), st.integers(), st.text(max_size=5), st.none(),
                              st.booleans()),
                    lambda inner: st.one_of(st.lists(inner, max_size=3),
                                            st.dictionaries(st.text(max_size=4), inner,
                                                            max_size=3)),
                    max_leaves=20))
def test_dumps_strict_always_strict(document):
    text = dumps_strict({"data": document})
    back = strict_loads(text)
    assert "data" in back
