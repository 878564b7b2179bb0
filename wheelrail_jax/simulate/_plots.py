"""PNG plots of a simulation, of the types of the paper's Fig. 16-21 (matplotlib, Agg).

Each figure is drawn where the results have its columns:

- `normal_force_ws1_left_tread.png` (Fig. 16, 17): normal force of the left tread of the
  leading wheelset against time, with the static share of the weight per wheel;
- `lateral_ws1.png` (Fig. 18): lateral displacement `ws1_y_m` of the leading wheelset;
- `contact_points_ws1_<side>.png` (Fig. 19): the contact points on the tread and the flange
  of the outer wheel of the leading wheelset, on the wheel profile and against time;
- `flange_normal_force.png` (Fig. 20): flange normal force of the outer wheel of the
  leading wheelset and, for a vehicle, of the leading wheelset of the rear bogie (ws3);
- `kbtnh_inputs_ws1_<side>_flange.png` (Fig. 21): the KBTNH inputs g, psi, nu, alpha, chi
  at that flange (non-Hertzian runs only).

The outer wheel is the right one in a curve to the left (`curve_radius_m > 0` in the
summary), the left one in a curve to the right; on tangent track the wheel whose flange
carries more load. Values are drawn only while the contact is closed (normal force > 0).
The full circular arc (`curve_start_m` to `curve_end_m`, passed by the leading wheelset)
is shaded on the time plots.
"""

from __future__ import annotations

import pathlib
import re
import typing

import numpy as np

from ._output import check_output_dir

__all__ = ["plot_results"]

_KBTNH = (("g", "g [-]"), ("psi", "psi [-]"), ("nu", "nu [-]"), ("alpha", "alpha [rad]"),
          ("chi", "chi [-]"))


def _wheelsets(columns) -> list[int]:
    return sorted(int(m.group(1)) for c in columns if (m := re.fullmatch(r"ws(\d+)_y_m", c)))


def _scenario(summary) -> dict:
    scenario = summary.get("scenario")
    return scenario if isinstance(scenario, dict) else {}


def _outer_side(columns, summary, ws: int) -> str:
    radius = _scenario(summary).get("curve_radius_m")
    if isinstance(radius, (int, float)) and radius != 0:
        return "right" if radius > 0 else "left"
    loads = {side: float(np.mean(np.abs(columns.get(f"ws{ws}_{side}_flange_N_N", [0.0]))))
             for side in ("left", "right")}
    return "right" if loads["right"] > loads["left"] else "left"


def _outer_word(summary) -> str:
    radius = _scenario(summary).get("curve_radius_m")
    return "outer" if isinstance(radius, (int, float)) and radius != 0 else "flanging"


def _in_contact(columns, stem: str, values: np.ndarray) -> np.ndarray:
    """`values` where the contact `stem` is closed, NaN elsewhere (gaps in the line)."""
    normal = columns.get(f"{stem}_N_N")
    if normal is None:
        return values
    return np.where(np.asarray(normal) > 0, values, np.nan)


def _curve_span(ax, columns, summary) -> None:
    scenario = _scenario(summary)
    start, end = scenario.get("curve_start_m"), scenario.get("curve_end_m")
    s = columns.get("ws1_s_m")
    if s is None or not isinstance(start, (int, float)) or not isinstance(end, (int, float)):
        return
    t = columns["time_s"]
    if s.size < 2 or np.any(np.diff(s) <= 0) or end < s[0] or start > s[-1]:
        return
    t0, t1 = np.interp([start, end], s, t)
    ax.axvspan(t0, t1, color="0.9", zorder=0, label="full arc (ws1)")


def _figure(rows: int = 1, height: float = 3.6, sharex: bool = True):
    from matplotlib.figure import Figure  # no pyplot: no global backend state

    fig = Figure(figsize=(8.0, height * rows), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    return fig, axes


def _title(summary, text: str) -> str:
    name = summary.get("name") or _scenario(summary).get("name")
    method = summary.get("method")
    extra = ", ".join(str(x) for x in (name, method) if x)
    return f"{text}\n{extra}" if extra else text


def _time_axis(ax, t: np.ndarray) -> None:
    """Label the time axis and span the whole run, in contact or not."""
    ax.set_xlabel("time [s]")
    if t.size > 1:
        ax.set_xlim(t[0], t[-1])


def _save(fig, path: pathlib.Path, written: list) -> None:
    for ax in fig.axes:
        ax.title.set_fontsize("medium")
    fig.savefig(path, dpi=120)
    written.append(path)


def _static_wheel_load(summary, n_wheelsets: int) -> float | None:
    scenario = _scenario(summary)
    mass, g = scenario.get("total_mass_kg"), scenario.get("gravity_m_s2")
    if isinstance(mass, (int, float)) and isinstance(g, (int, float)) and n_wheelsets:
        return mass * g / (2 * n_wheelsets)
    return None


def _plot_tread_normal(columns, summary, out, written, wheelsets) -> None:
    key = "ws1_left_tread_N_N"
    if key not in columns:
        return
    t = columns["time_s"]
    fig, (ax,) = _figure()
    _curve_span(ax, columns, summary)
    ax.plot(t, columns[key] * 1e-3, lw=0.8, label="ws1 left tread")
    static = _static_wheel_load(summary, len(wheelsets))
    if static is not None:
        ax.axhline(static * 1e-3, color="k", ls="--", lw=0.8,
                   label=f"static m g / (2 x {len(wheelsets)}) = {static * 1e-3:.2f} kN")
    _time_axis(ax, columns["time_s"])
    ax.set_ylabel("normal force [kN]")
    ax.set_title(_title(summary, "Normal force, left tread of the leading wheelset "
                                 "(Fig. 16/17 type)"))
    ax.legend(loc="best", fontsize="small")
    _save(fig, out / "normal_force_ws1_left_tread.png", written)


def _plot_lateral(columns, summary, out, written) -> None:
    if "ws1_y_m" not in columns:
        return
    fig, (ax,) = _figure()
    _curve_span(ax, columns, summary)
    ax.plot(columns["time_s"], columns["ws1_y_m"] * 1e3, lw=0.8, label="ws1")
    ax.axhline(0.0, color="k", lw=0.5)
    _time_axis(ax, columns["time_s"])
    ax.set_ylabel("lateral displacement y [mm] (+ left)")
    ax.set_title(_title(summary, "Lateral motion of the leading wheelset (Fig. 18 type)"))
    _save(fig, out / "lateral_ws1.png", written)


def _wheel_curve(summary):
    """`(name, z)`: the run's wheel profile name and its height function z(y) [m] (NumPy
    arrays in and out); the analytic S1002 unless a profile file is named."""
    from ..profiles import s1002_height, wheel_profile

    name = "s1002"
    for holder in (summary.get("parameters"), summary):
        wheel = holder.get("wheel") if isinstance(holder, dict) else None
        if isinstance(wheel, dict) and isinstance(wheel.get("profile"), str):
            name = wheel["profile"]
            break
    if name.strip().lower() != "s1002":
        try:
            profile = wheel_profile(name)
            return (profile.name or name), (lambda y: np.asarray(profile.z(y))), (
                profile.y_min, profile.y_max)
        except (ValueError, OSError):
            name = "s1002"
    return "s1002", (lambda y: s1002_height(np.clip(y, -0.0695, 0.060))), (-0.0695, 0.060)


def _plot_contact_points(columns, summary, out, written, side) -> None:
    stems = [f"ws1_{side}_{zone}" for zone in ("tread", "flange")]
    if not all(f"{s}_wheel_u_m" in columns and f"{s}_N_N" in columns for s in stems):
        return
    name, height, (y_min, y_max) = _wheel_curve(summary)
    t = columns["time_s"]
    fig, (ax_p, ax_t) = _figure(2, sharex=False)
    y = np.linspace(y_min, y_max, 1500)
    ax_p.plot(y * 1e3, height(y) * 1e3, color="0.6", lw=1.2, label=f"{name} profile")
    for stem, zone, colour in zip(stems, ("tread", "flange"), ("C0", "C3")):
        u = columns[f"{stem}_wheel_u_m"][columns[f"{stem}_N_N"] > 0]
        if u.size:
            ax_p.plot(u * 1e3, height(u) * 1e3, "o", ms=3, color=colour,
                      alpha=0.5, label=f"{zone} contact points (n = {u.size}, "
                                       f"u_w {u.min() * 1e3:.1f} to {u.max() * 1e3:.1f} mm)")
        ax_t.plot(t, _in_contact(columns, stem, columns[f"{stem}_wheel_u_m"]) * 1e3, lw=0.8,
                  marker=".", ms=2, color=colour, label=zone)
    ax_p.invert_yaxis()
    ax_p.set_xlabel("wheel profile coordinate u_w [mm] (field side +)")
    ax_p.set_ylabel("z [mm] (down +)")
    ax_p.legend(loc="best", fontsize="small")
    ax_p.set_title(_title(summary, f"Contact points, {side} ({_outer_word(summary)}) wheel of "
                                   "the leading wheelset (Fig. 19 type)"))
    _curve_span(ax_t, columns, summary)
    _time_axis(ax_t, t)
    ax_t.set_ylabel("contact point u_w [mm]")
    ax_t.legend(loc="best", fontsize="small")
    _save(fig, out / f"contact_points_ws1_{side}.png", written)


def _plot_flange_normal(columns, summary, out, written, wheelsets) -> None:
    lines = [(ws, _outer_side(columns, summary, ws)) for ws in (1, 3) if ws in wheelsets]
    lines = [(ws, side) for ws, side in lines if f"ws{ws}_{side}_flange_N_N" in columns]
    if not lines:
        return
    fig, (ax,) = _figure()
    _curve_span(ax, columns, summary)
    for ws, side in lines:
        ax.plot(columns["time_s"], columns[f"ws{ws}_{side}_flange_N_N"] * 1e-3, lw=0.8,
                label=f"ws{ws} {side} flange")
    _time_axis(ax, columns["time_s"])
    ax.set_ylabel("flange normal force [kN]")
    ax.set_title(_title(summary, "Flange normal force, outer wheel of the leading "
                                 "wheelset(s) (Fig. 20 type)"))
    ax.legend(loc="best", fontsize="small")
    _save(fig, out / "flange_normal_force.png", written)


def _plot_kbtnh(columns, summary, out, written, side, wheelsets) -> None:
    stems = [f"ws{ws}_{_outer_side(columns, summary, ws)}_flange" for ws in (1, 3)
             if ws in wheelsets]
    stems = [s for s in stems if all(f"{s}_{name}" in columns for name, _ in _KBTNH)]
    if not stems:
        return
    fig, axes = _figure(len(_KBTNH), height=1.9)
    for ax, (name, label) in zip(axes, _KBTNH):
        _curve_span(ax, columns, summary)
        for stem in stems:
            ax.plot(columns["time_s"], _in_contact(columns, stem, columns[f"{stem}_{name}"]),
                    lw=0.8, marker=".", ms=2, label=stem.replace("_", " "))
        ax.set_ylabel(label)
    axes[0].legend(loc="best", fontsize="small")
    _time_axis(axes[-1], columns["time_s"])
    axes[0].set_title(_title(summary, "KBTNH inputs at the outer flange (Fig. 21 type)"))
    _save(fig, out / f"kbtnh_inputs_ws1_{side}_flange.png", written)


def plot_results(columns: typing.Mapping[str, np.ndarray], summary: typing.Mapping,
                 out_dir) -> list[pathlib.Path]:
    """Write PNG plots of the paper's Fig. 16-21 types (see the module docstring).

    **Arguments:**

    - `columns`: the results by column name (`read_results` or `SimulationResult.columns`;
      `time_s` [s] and the `ws{i}_...` columns of results.csv, SI units).
    - `summary`: the run's summary (`scenario.curve_radius_m`, `curve_start_m`,
      `curve_end_m`, `total_mass_kg`, `gravity_m_s2` are used where present).
    - `out_dir`: folder for the PNG files (created if missing; checked before drawing).

    **Returns:** the paths written, in figure order; figures whose columns are missing are
    left out (no rows: no figure).
    """
    out = check_output_dir(out_dir)
    if "time_s" not in columns:
        raise ValueError("plot_results: no 'time_s' column")
    columns = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
    if columns["time_s"].size == 0:
        return []
    summary = dict(summary)
    wheelsets = _wheelsets(columns)
    written: list[pathlib.Path] = []
    _plot_tread_normal(columns, summary, out, written, wheelsets)
    _plot_lateral(columns, summary, out, written)
    if 1 in wheelsets:
        side = _outer_side(columns, summary, 1)
        _plot_contact_points(columns, summary, out, written, side)
        _plot_flange_normal(columns, summary, out, written, wheelsets)
        _plot_kbtnh(columns, summary, out, written, side, wheelsets)
    return written
