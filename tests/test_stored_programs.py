"""Stored traced programs (`wheelrail_jax._stored`, module docstring of
`wheelrail_jax.compilation`): a later process calls the exported program instead of tracing.

A fresh function from `make_scaled`, wrapped anew, stands for a new process: the same
qualified name (hence the same stored entries) and empty in-memory programs and jit caches.
`TRACES` counts how often a function body runs, i.e. is traced."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail_jax  # noqa: F401  (x64)
from wheelrail_jax import compilation, contact
from wheelrail_jax._stored import prefetch, stored_jit
from wheelrail_jax.contact import (ContactModel, evaluate_contacts, solve_vertical_load,
                                   static_contact)
from wheelrail_jax.geometry import WheelsetGeometry, WheelsetState
from wheelrail_jax.profiles._library import rail_profile, wheel_profile
from wheelrail_jax.profiles._split import split_tread_flange
from wheelrail_jax.track import tangent_track

TRACES = []


class Scaled(eqx.Module):
    value: jax.Array
    factor: float = eqx.field(static=True)


def make_scaled():
    def scaled(params, x, power):
        TRACES.append(power)
        y = params["a"] * jnp.sin(x) ** power + params["b"]
        return Scaled(value=y, factor=2.0), jnp.sum(y)

    return scaled


def inputs():
    return {"a": jnp.asarray(1.5), "b": jnp.asarray(0.25)}, jnp.linspace(0.1, 0.9, 3)


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """Stored programs on, in a temporary folder (the suite's own cache is elsewhere)."""
    monkeypatch.delenv("WHEELRAIL_NO_COMPILATION_CACHE", raising=False)
    monkeypatch.setitem(compilation._enabled, "folder", tmp_path)
    TRACES.clear()
    return compilation.stored_programs_dir()


def entries(folder):
    return sorted(folder.glob("*.pkl")) if folder.is_dir() else []


def assert_same(a, b):
    assert jax.tree_util.tree_structure(a) == jax.tree_util.tree_structure(b)
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_a_later_process_calls_the_stored_program_without_tracing(folder):
    params, x = inputs()
    reference = eqx.filter_jit(make_scaled())(params, x, 3)
    TRACES.clear()
    first = stored_jit(make_scaled())(params, x, 3)
    assert TRACES == [3] and len(entries(folder)) == 1
    later = stored_jit(make_scaled())(params, x, 3)  # a new process: empty memory
    assert TRACES == [3]
    assert_same(first, reference)
    assert_same(later, reference)
    assert later[0].factor == 2.0
    # another static value or shape is another program
    stored_jit(make_scaled())(params, x, 2)
    stored_jit(make_scaled())(params, jnp.linspace(0.1, 0.9, 4), 3)
    assert TRACES == [3, 2, 3] and len(entries(folder)) == 3


def test_a_function_keeps_its_most_recently_used_entries(folder, monkeypatch):
    """Beyond `MAX_ENTRIES` entries of one function, storing a new one deletes the least
    recently used; reading an entry counts as a use."""
    import os

    from wheelrail_jax import _stored

    monkeypatch.setattr(_stored, "MAX_ENTRIES", 3)
    params, _ = inputs()
    paths = []
    for n in range(3):
        stored_jit(make_scaled())(params, jnp.ones(n + 1), 3)
        (new,) = set(entries(folder)) - set(paths)
        paths.append(new)
    for age, path in enumerate(paths):
        os.utime(path, (1e9 + age, 1e9 + age))  # oldest: the first shape
    first = paths[0]
    stored_jit(make_scaled())(params, jnp.ones(1), 3)  # read back: now the newest
    assert first.stat().st_mtime > 1e9 + 10
    TRACES.clear()
    stored_jit(make_scaled())(params, jnp.ones(4), 3)  # a fourth shape: one entry goes
    assert len(entries(folder)) == 3 and first in entries(folder)
    stored_jit(make_scaled())(params, jnp.ones(2), 3)  # the least recently used was traced
    assert TRACES == [3, 3]


@pytest.mark.parametrize("damage", [b"", b"not a pickle", None])
def test_a_damaged_or_mismatched_entry_is_traced_again_and_rewritten(folder, damage):
    params, x = inputs()
    reference = stored_jit(make_scaled())(params, x, 3)
    (path,) = entries(folder)
    if damage is None:  # a valid entry of another key under this name
        stored_jit(make_scaled())(params, x, 2)
        other = next(p for p in entries(folder) if p != path)
        path.write_bytes(other.read_bytes())
    else:
        path.write_bytes(damage)
    TRACES.clear()
    assert_same(stored_jit(make_scaled())(params, x, 3), reference)
    assert TRACES == [3]
    stored_jit(make_scaled())(params, x, 3)  # rewritten: read back without tracing
    assert TRACES == [3]


def test_switched_off_by_the_environment_and_without_the_cache(folder, monkeypatch):
    params, x = inputs()
    monkeypatch.setenv("WHEELRAIL_NO_COMPILATION_CACHE", "1")
    assert compilation.stored_programs_dir() is None
    stored_jit(make_scaled())(params, x, 3)
    monkeypatch.delenv("WHEELRAIL_NO_COMPILATION_CACHE")
    monkeypatch.delitem(compilation._enabled, "folder")
    assert compilation.stored_programs_dir() is None
    stored_jit(make_scaled())(params, x, 3)
    assert TRACES == [3, 3] and entries(folder) == []


def test_traced_calls_do_not_use_stored_programs(folder):
    params, x = inputs()
    wrapped = stored_jit(make_scaled())
    wrapped(params, x, 3)
    TRACES.clear()

    def loss(a):
        return wrapped({"a": a, "b": params["b"]}, x, 3)[1]

    grad = jax.grad(loss)(jnp.asarray(1.5))
    assert TRACES == [3] and len(entries(folder)) == 1  # traced, nothing stored
    assert float(grad) == pytest.approx(float(jnp.sum(jnp.sin(x) ** 3)), rel=1e-12)


@pytest.fixture(scope="module")
def wheelset():
    geometry = WheelsetGeometry.build(split_tread_flange(wheel_profile("s1002")),
                                      nominal_radius=0.46)
    return geometry, tangent_track(rail_profile("uic60", 1 / 40))


def test_contact_pipeline_gives_the_traced_result(folder, wheelset):
    """Equinox modules in and out (static fields, absent wrapper fields), read back."""
    geometry, track = wheelset
    state = WheelsetState(y=0.002, z=0.45978)
    args = (ContactModel(method="hertz"), geometry, track, state, jnp.array([2.0, 0.0, 0.0]),
            jnp.array([0.0, 4.35, 0.0]))
    traced = eqx.filter_jit(evaluate_contacts)(*args)
    stored = stored_jit(evaluate_contacts)(*args)
    assert len(entries(folder)) == 1
    assert_same(stored, traced)
    assert_same(stored_jit(evaluate_contacts)(*args), traced)  # read back
    assert float(np.max(np.asarray(traced.normal_force))) > 1e3


@pytest.mark.slow  # two compilations of the loaded solve (half a minute)
def test_static_contact_gives_the_traced_result(folder, monkeypatch, wheelset):
    """The loaded Hertz solve through a stored program: identical to the traced path."""
    geometry, track = wheelset
    model = ContactModel(method="hertz")

    def solve(jitted):
        monkeypatch.setattr(contact, "_solve_load", jitted)
        return static_contact(model, geometry, track, shift=0.002, vertical_load=1e4)

    traced = solve(eqx.filter_jit(solve_vertical_load))
    stored = solve(stored_jit(solve_vertical_load))
    assert len(entries(folder)) == 1
    assert_same(solve(stored_jit(solve_vertical_load)), traced)  # read back
    assert_same(stored, traced)
    assert bool(stored.converged)
    assert float(stored.vertical_force[0]) == pytest.approx(1e4, rel=1e-3)


def test_prefetch_loads_the_program_of_the_same_hint(folder):
    params, x = inputs()
    name = f"{__name__}.make_scaled.<locals>.scaled"
    prefetch(name, "options A")  # no pointer yet: nothing to load
    reference = stored_jit(make_scaled())(params, x, 3)
    (entry,) = entries(folder)
    prefetch(name, "options A")  # reads the entry now, compiles it in the background
    entry.unlink()  # so only the prefetched program can serve the call
    assert_same(stored_jit(make_scaled())(params, x, 3), reference)
    assert TRACES == [3] and entries(folder) == []
    # a prefetched program of other inputs is not used
    stored_jit(make_scaled())(params, x, 3)
    prefetch(name, "options A")
    assert_same(stored_jit(make_scaled())(params, x, 2)[0].value,
                eqx.filter_jit(make_scaled())(params, x, 2)[0].value)
    assert TRACES == [3, 3, 2, 2]
