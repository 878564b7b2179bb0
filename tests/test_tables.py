"""KBTNH table files and the generation driver (resumable, multi-device, CLI)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import wheelrail_jax  # noqa: F401
from wheelrail_jax.cli import main
from wheelrail_jax.tables import (
    PAPER_GRID,
    KbtnhTable,
    generate_table,
    load_table,
    save_table,
    table_grid,
)

TINY = {
    "g": [0.5, 2.0],
    "psi": [-0.5, 0.5],
    "v": [0.0, 0.5, 2.0],
    "alpha": [-np.pi / 2, 0.0, np.pi / 2],
    "chi": [0.0, 1.0],
}
SETTINGS = {"n_strips": 16, "n_x": 16}


def test_paper_grid_is_tab2():
    axes = table_grid("paper")
    assert [axes[k].size for k in ("g", "psi", "v", "alpha", "chi")] == [8, 11, 23, 7, 8]
    assert axes["v"][-1] == 12.0 and axes["chi"][-1] == 2.0 and axes["g"][-1] == 5.0
    ext = table_grid("extended")
    assert ext["g"][-1] >= 10.0
    assert set(PAPER_GRID["psi"]) <= set(ext["psi"].tolist())


def test_grid_validation():
    with pytest.raises(ValueError, match="unknown grid"):
        table_grid("huge")
    with pytest.raises(ValueError, match="ascending"):
        table_grid({**TINY, "v": [0.0, 2.0, 1.0]})
    with pytest.raises(ValueError, match="alpha"):
        table_grid({**TINY, "alpha": [0.0, 2.0]})
    with pytest.raises(ValueError, match="psi"):
        table_grid({**TINY, "psi": [-1.0, 0.0]})
    with pytest.raises(ValueError, match="solver"):
        generate_table(TINY, "magic", progress=False)


def test_generate_resume_and_roundtrip(tmp_path):
    out = tmp_path / "t.npz"
    first = generate_table(TINY, "fastsim", out, settings=SETTINGS, progress=False)
    assert first.info["shapes_computed_this_run"] == 4
    chunks = sorted((tmp_path / "t.npz.chunks").glob("*.npz"))
    assert len(chunks) == 4
    chunks[1].unlink()  # as if interrupted before this shape
    again = generate_table(TINY, "fastsim", out, settings=SETTINGS, progress=False)
    assert again.info["shapes_computed_this_run"] == 1
    assert np.array_equal(np.asarray(first.values), np.asarray(again.values))
    loaded = load_table(out)
    assert np.array_equal(np.asarray(loaded.values), np.asarray(first.values))
    assert loaded.info["solver"] == "fastsim" and loaded.info["settings"] == SETTINGS
    assert "rho = G c/p_max" in loaded.info["normalisation"]
    # Different settings do not reuse the chunks.
    other = generate_table(TINY, "fastsim", out, settings={"n_strips": 8, "n_x": 8},
                           progress=False)
    assert other.info["shapes_computed_this_run"] == 4
    # Zero creepage -> zero force; values bounded by full sliding.
    vals = np.asarray(first.values)
    assert np.allclose(vals[:, :, 0, :, 0], 0.0)
    assert np.max(np.hypot(vals[..., 0], vals[..., 1])) <= 1.02


def test_bad_files(tmp_path):
    with pytest.raises(OSError):
        load_table(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_text("not a zip")
    with pytest.raises(ValueError, match="not a KBTNH table"):
        load_table(junk)
    partial = tmp_path / "partial.npz"
    np.savez_compressed(partial, g=np.arange(2.0))
    with pytest.raises(ValueError, match="lacks"):
        load_table(partial)
    table = generate_table(TINY, "fastsim", settings=SETTINGS, progress=False)
    path = save_table(table, tmp_path / "ok.npz")
    with np.load(path) as data:
        content = dict(data)
    content["format_version"] = np.int64(99)
    np.savez_compressed(tmp_path / "future.npz", **content)
    with pytest.raises(ValueError, match="format 99"):
        load_table(tmp_path / "future.npz")
    content["format_version"] = np.int64(1)
    content["values"] = content["values"][:1]
    np.savez_compressed(tmp_path / "shape.npz", **content)
    with pytest.raises(ValueError, match="shape"):
        load_table(tmp_path / "shape.npz")
    with pytest.raises(ValueError, match="NaN"):
        KbtnhTable(**{k: table.__getattribute__(k) for k in ("g", "psi", "v", "alpha", "chi")},
                   values=np.full(table.values.shape, np.nan), poisson_ratio=0.3)


def test_cli_generate(tmp_path, capsys):
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps(TINY))
    out = tmp_path / "cli.npz"
    code = main(["tables", "generate", "--grid", str(grid), "--solver", "fastsim",
                 "--output", str(out), "--settings", json.dumps(SETTINGS), "--no-progress"])
    assert code == 0 and out.is_file()
    assert "72 cases" in capsys.readouterr().out
    assert main(["tables", "generate", "--grid", "nope", "--output", str(out)]) == 2
    assert main(["tables", "generate", "--grid", str(grid), "--solver", "fastsim",
                 "--output", str(tmp_path / "x.txt")]) == 2


def test_two_devices_shard_the_batch(tmp_path):
    """With two (forced host) devices the creepage batch is sharded; same values."""
    script = (
        "import json, numpy as np, jax, wheelrail_jax\n"
        "from wheelrail_jax.tables import generate_table\n"
        f"t = generate_table({TINY!r}, 'fastsim', settings={SETTINGS!r}, progress=False)\n"
        "print(json.dumps({'n': len(jax.local_devices()), 'v': np.asarray(t.values).tolist()}))\n"
    )
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2",
           "JAX_PLATFORMS": "cpu"}
    res = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=120, check=True)
    data = json.loads(res.stdout.strip().splitlines()[-1])
    assert data["n"] == 2
    single = generate_table(TINY, "fastsim", settings=SETTINGS, progress=False)
    assert np.allclose(np.array(data["v"]), np.asarray(single.values), atol=1e-12)


def test_scaled_format_and_exact_grid_size(tmp_path):
    """Unscaled tables are written as format 1, scaled ones as format 2 with their scale
    factors (required on reading); the exact solver's grid is refined along x on elongated
    shapes only, and not beyond mx_max."""
    from wheelrail_jax.tables import creep_scales, exact_grid_size

    plain = generate_table(TINY, "fastsim", settings=SETTINGS, progress=False)
    scaled = generate_table({**TINY, "creep_scaling": "kalker"}, "fastsim", settings=SETTINGS,
                            progress=False)
    for table, version in ((plain, 1), (scaled, 2)):
        path = save_table(table, tmp_path / f"v{version}.npz")
        with np.load(path) as data:
            assert int(data["format_version"]) == version
            content = dict(data)
        back = load_table(path)
        assert np.array_equal(np.asarray(back.values), np.asarray(table.values))
    assert back.info["creep_scaling"] == "kalker"
    kv, kc = creep_scales(np.array(TINY["g"]), "kalker", 0.3)
    assert np.allclose(np.asarray(back.v_scale), kv) and np.allclose(np.asarray(back.chi_scale), kc)
    # Scaled nodes are solved at the normalised creepage u / k(g).
    from wheelrail_jax import Material
    from wheelrail_jax.tables import shape_solver

    fun = shape_solver("fastsim", 2.0, 0.5, SETTINGS, Material())
    direct = np.asarray(fun(np.array([[0.5 / kv[1], 0.0, 1.0 / kc[1]]])))[0]
    assert np.allclose(np.asarray(back.values)[1, 1, 1, 1, 1], direct, atol=1e-12)
    del content["v_scale"]
    np.savez_compressed(tmp_path / "noscale.npz", **content)
    with pytest.raises(ValueError, match="v_scale"):
        load_table(tmp_path / "noscale.npz")
    with pytest.raises(ValueError, match="creep_scaling"):
        table_grid({**TINY, "creep_scaling": "magic"})
    base = {"mx": 24, "my": 24, "mx_max": 48}
    assert exact_grid_size(0.2, base) == (24, 24)
    assert exact_grid_size(1.0, base) == (24, 24)
    assert exact_grid_size(5.0, base) == (40, 24)
    assert exact_grid_size(10.0, base) == (48, 24)
    assert exact_grid_size(10.0, {"mx": 24, "my": 24}) == (24, 24)
