import jax.numpy as jnp

import wheelrail_jax


def test_public_api_is_complete_and_float64():
    missing = [name for name in wheelrail_jax.__all__ if not hasattr(wheelrail_jax, name)]
    assert missing == []
    assert jnp.asarray(1.0).dtype == jnp.float64


def test_cli_lists_every_subcommand():
    from wheelrail_jax.cli import build_parser

    parser = build_parser()
    choices = next(a for a in parser._actions if a.dest == "command").choices
    assert set(choices) == {"geometry", "creep", "static", "tables", "simulate", "calibrate", "sweep", "demo"}
