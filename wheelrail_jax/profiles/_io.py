"""Profile files: CONTACT/SIMPACK `.prw`/`.prr`, MiniProf `.ban`/`.whl`, two-column tables.

Every reader returns a `Profile` in the convention of `docs/conventions.md` (metres, y
positive to the field side, z downwards) and raises `ProfileError` naming the file and,
where it applies, the line for: a missing section, an unparsable or non-finite number,
too few points, lateral coordinates that are not strictly monotonic, and a profile whose
size shows the wrong units (see `Profile.from_points`).

**SIMPACK / CONTACT** (`formulas.md` §1.2): `!` starts a comment; `key = value` pairs in
`header.begin ... header.end` and `spline.begin ... spline.end`; points, two or three
columns (`y z [weight]`, the weight is ignored), between `point.begin` and `point.end`.
The header options are applied in SIMPACK's order: `shift.y`/`shift.z` (added), `rotate`
(about x, `y' = y cos a - z sin a`, `z' = y sin a + z cos a`; the sign convention is not
documented in the sources consulted, and the known files use 0), clipping to
`bound.y/z.min ... max` (skipped where min > max, as in the benchmark files),
`mirror.y`/`mirror.z` (sign flips), `inversion` (point order; no effect on the spline).
Lengths are divided by `units.len.f` (user units per metre, default 1000 = mm), angles
by `units.ang.f` (default 1 = rad). The result is CONTACT's canonical right-side profile,
which is the `Profile` convention. `type` in the header (0 rail, 1 wheel) gives the kind,
else the extension (`.prw` wheel, `.prr` rail); MiniProf `.whl` is a wheel, `.ban` a rail.
A file whose declared kind differs from the requested `kind` raises `ProfileError`.

**MiniProf**: a `key=value` header (e.g. `XYPoints=495`, `ColumnDef=X,Y`), then one `X,Y`
pair per line in mm. The files carry no processing options; measured profiles usually need
`mirror_y=True, mirror_z=True` to reach the `Profile` convention.

**Tables** (any other extension): two numeric columns `y, z` separated by commas,
semicolons or blanks; `#` starts a comment; one non-numeric header line is allowed
before the data. Millimetres unless `units="m"`.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from ._profile import Profile, ProfileError

_SIMPACK_EXTENSIONS = {".prw": "wheel", ".prr": "rail"}
_MINIPROF_EXTENSIONS = {".whl": "wheel", ".ban": "rail"}
_UNITS = {"mm": 1e-3, "m": 1.0}
_SEPARATORS = re.compile(r"[,;\s]+")


def _parse_number(text: str, path, line_no: int) -> float:
    try:
        value = float(text.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise ProfileError(f"{path}:{line_no}: cannot read a number from {text!r}") from None
    if not math.isfinite(value):
        raise ProfileError(f"{path}:{line_no}: non-finite value {text!r}")
    return value


def _point(fields, path, line_no: int) -> tuple[float, float, int]:
    """(y, z, line number) from the first two fields of a data line."""
    return _parse_number(fields[0], path, line_no), _parse_number(fields[1], path, line_no), line_no


def _columns(points):
    """Arrays y, z, line numbers from the `_point` tuples (empty arrays for none)."""
    return tuple(np.array(c) for c in zip(*points)) if points else (np.empty(0),) * 3


def _check_points(y, z, lines, path, kind, name) -> Profile:
    """Validate with line numbers, then build the Profile."""
    y, z, lines = np.asarray(y, float), np.asarray(z, float), np.asarray(lines)
    if y.size < 4:
        raise ProfileError(f"{path}: a profile needs at least 4 points, found {y.size}")
    dy = np.diff(y)
    if not (np.all(dy > 0) or np.all(dy < 0)):
        ascending = np.count_nonzero(dy > 0) >= np.count_nonzero(dy < 0)
        bad = int(np.flatnonzero(dy <= 0 if ascending else dy >= 0)[0])
        raise ProfileError(
            f"{path}:{lines[bad + 1]}: lateral coordinates must be strictly monotonic; "
            f"y = {y[bad]:.6g} m (line {lines[bad]}) is followed by y = {y[bad + 1]:.6g} m"
        )
    try:
        return Profile.from_points(y, z, kind=kind, name=name)
    except ProfileError as error:
        raise ProfileError(f"{path}: {error}") from None


def _check_kind(path, wanted, declared, where) -> None:
    """A file that declares itself a wheel (rail) profile cannot be read as a rail (wheel)."""
    if wanted is not None and wanted != declared:
        raise ProfileError(
            f"{path}: the file is a {declared} profile ({where}), not a {wanted} profile"
        )


def _read_lines(path) -> list[str]:
    try:
        return Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as error:
        raise ProfileError(f"{path}: cannot read the file ({error.strerror})") from None


def _read_simpack(path, kind):
    options: dict[str, tuple[str, int]] = {}
    points: list[tuple[float, float, int]] = []
    section = None
    seen_points = False
    for line_no, raw in enumerate(_read_lines(path), start=1):
        line = raw.split("!", 1)[0].strip()
        if not line:
            continue
        key = line.lower()
        if key in ("header.begin", "spline.begin"):
            section = key.split(".")[0]
            continue
        if key in ("header.end", "spline.end"):
            section = None
            continue
        if key == "point.begin":
            section, seen_points = "point", True
            continue
        if key == "point.end":
            section = "spline"
            continue
        if section == "point":
            fields = line.split()
            if len(fields) not in (2, 3):
                raise ProfileError(
                    f"{path}:{line_no}: expected 2 or 3 columns (y z [weight]), got {len(fields)}"
                )
            points.append(_point(fields, path, line_no))
        elif section in ("header", "spline") and "=" in line:
            k, v = line.split("=", 1)
            options[f"{section}:{k.strip().lower()}"] = (v.strip(), line_no)
    if not seen_points:
        raise ProfileError(f"{path}: no 'point.begin' ... 'point.end' section")
    if section == "point":
        raise ProfileError(f"{path}: 'point.begin' without 'point.end'")

    def option(key, default):
        value = options.get(f"spline:{key}")
        return default if value is None else _parse_number(value[0].strip("'\""), path, value[1])

    file_type = options.get("header:type")
    if file_type is not None:
        code = _parse_number(file_type[0], path, file_type[1])
        if code not in (0.0, 1.0):
            raise ProfileError(
                f"{path}:{file_type[1]}: header type must be 0 (rail) or 1 (wheel)"
            )
        declared = "wheel" if code == 1.0 else "rail"
        _check_kind(path, kind, declared, f"header type = {int(code)}, line {file_type[1]}")
    else:
        declared = _SIMPACK_EXTENSIONS[Path(path).suffix.lower()]
        _check_kind(path, kind, declared, f"extension {Path(path).suffix}")
    kind = declared
    length_factor = option("units.len.f", 1000.0)
    angle_factor = option("units.ang.f", 1.0)
    if length_factor <= 0 or angle_factor <= 0:
        raise ProfileError(f"{path}: units.len.f and units.ang.f must be positive")
    y, z, lines = _columns(points)
    y = y + option("shift.y", 0.0)
    z = z + option("shift.z", 0.0)
    angle = option("rotate", 0.0) / angle_factor
    if angle:
        y, z = y * math.cos(angle) - z * math.sin(angle), y * math.sin(angle) + z * math.cos(angle)
    keep = np.ones(y.shape, dtype=bool)
    for axis, values in (("y", y), ("z", z)):
        lo, hi = option(f"bound.{axis}.min", 1.0), option(f"bound.{axis}.max", 0.0)
        if lo <= hi:
            keep &= (values >= lo) & (values <= hi)
    y, z, lines = y[keep], z[keep], lines[keep]
    if option("mirror.y", 0.0):
        y = -y
    if option("mirror.z", 0.0):
        z = -z
    if option("inversion", 0.0):
        y, z, lines = y[::-1], z[::-1], lines[::-1]
    return y / length_factor, z / length_factor, lines, kind


def _read_miniprof(path):
    header: dict[str, tuple[str, int]] = {}
    points: list[tuple[float, float, int]] = []
    for line_no, raw in enumerate(_read_lines(path), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if "=" in line:
            if points:
                raise ProfileError(f"{path}:{line_no}: header line after the data")
            k, v = line.split("=", 1)
            header[k.strip().lower()] = (v.strip(), line_no)
            continue
        if not header:
            continue  # a title line before the header
        fields = [f for f in _SEPARATORS.split(line) if f]
        if len(fields) != 2:
            raise ProfileError(f"{path}:{line_no}: expected 'X,Y', got {line!r}")
        points.append(_point(fields, path, line_no))
    if not header:
        raise ProfileError(f"{path}: no MiniProf 'key=value' header")
    if not points:
        raise ProfileError(f"{path}: no X,Y data after the header")
    columns = header.get("columndef")
    if columns is not None and [c.strip().upper() for c in columns[0].split(",")[:2]] != ["X", "Y"]:
        raise ProfileError(
            f"{path}:{columns[1]}: ColumnDef must start with X,Y, got {columns[0]!r}"
        )
    count = header.get("xypoints")
    if count is not None and int(_parse_number(count[0], path, count[1])) != len(points):
        raise ProfileError(
            f"{path}:{count[1]}: header announces {count[0]} points, the file holds {len(points)}"
        )
    y, z, lines = _columns(points)
    return y * 1e-3, z * 1e-3, lines


def _read_table(path, units):
    if units not in _UNITS:
        raise ProfileError(f"{path}: units must be 'mm' or 'm', got {units!r}")
    points: list[tuple[float, float, int]] = []
    first = True
    for line_no, raw in enumerate(_read_lines(path), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = [f for f in _SEPARATORS.split(line) if f]
        if first:
            first = False
            try:
                [float(f) for f in fields]
            except ValueError:
                continue  # a header line such as "y_mm,z_mm"
        if len(fields) != 2:
            raise ProfileError(f"{path}:{line_no}: expected 2 columns (y, z), got {len(fields)}")
        points.append(_point(fields, path, line_no))
    if not points:
        raise ProfileError(f"{path}: no data")
    y, z, lines = _columns(points)
    return y * _UNITS[units], z * _UNITS[units], lines


def read_profile(
    path: str | os.PathLike,
    kind: str | None = None,
    *,
    mirror_y: bool = False,
    mirror_z: bool = False,
    units: str = "mm",
    name: str | None = None,
) -> Profile:
    """Read a wheel or rail profile file (format by extension; module docstring).

    **Arguments:**

    - `path`: `.prw`/`.prr` (CONTACT/SIMPACK), `.whl`/`.ban` (MiniProf) or any other
      extension for a two-column table.
    - `kind`: `"wheel"` or `"rail"`; by default from the SIMPACK header `type` or the
      extension (`.prw`/`.whl` wheel, `.prr`/`.ban` rail); required for tables. Where the
      file declares its kind, a different `kind` is an error (a wheel file used as a rail).
    - `mirror_y`, `mirror_z`: flip y or z after the file's own processing.
    - `units`: `"mm"` (default) or `"m"`, for tables only.
    - `name`: the profile's name; default the file name without extension.

    **Returns** a `Profile` in the `docs/conventions.md` convention.

    **Raises** `ProfileError` for missing, unreadable or malformed files (message with file
    and line) and for a declared kind other than `kind`.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if kind is not None and kind not in ("wheel", "rail"):
        raise ProfileError(f"{path}: kind must be 'wheel' or 'rail', got {kind!r}")
    if suffix in _SIMPACK_EXTENSIONS:
        y, z, lines, kind = _read_simpack(path, kind)
    elif suffix in _MINIPROF_EXTENSIONS:
        _check_kind(path, kind, _MINIPROF_EXTENSIONS[suffix], f"MiniProf extension {suffix}")
        y, z, lines = _read_miniprof(path)
        kind = _MINIPROF_EXTENSIONS[suffix]
    else:
        if kind is None:
            raise ProfileError(f"{path}: give kind='wheel' or kind='rail' for a table file")
        y, z, lines = _read_table(path, units)
    if mirror_y:
        y = -y
    if mirror_z:
        z = -z
    return _check_points(y, z, lines, path, kind, name if name is not None else path.stem)


def write_profile_csv(profile: Profile, path: str | os.PathLike, units: str = "mm") -> None:
    """Write the profile's knots as a two-column CSV table `y, z` (readable by
    `read_profile(path, kind=...)`).

    **Arguments:**

    - `profile`: the `Profile` to write.
    - `path`: output file.
    - `units`: `"mm"` (default) or `"m"`.
    """
    if units not in _UNITS:
        raise ValueError(f"units must be 'mm' or 'm', got {units!r}")
    y, z = profile.knots
    scale = 1.0 / _UNITS[units]
    lines = [f"# {profile.kind} profile {profile.name}".rstrip(), f"y_{units},z_{units}"]
    lines += [f"{a!r},{b!r}" for a, b in zip((y * scale).tolist(), (z * scale).tolist())]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
