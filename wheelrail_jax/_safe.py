"""Gradient-safe elementary operations (the double `where`): finite values and finite
derivatives where the plain operation would divide by zero or take the root of zero."""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["safe_norm", "safe_ratio", "safe_sqrt"]


def safe_ratio(numerator, denominator, valid=None, default=0.0):
    """`numerator / denominator` where `valid` (default: `denominator != 0`), else
    `default`; the division never sees an invalid denominator, so gradients stay finite."""
    valid = denominator != 0.0 if valid is None else valid
    return jnp.where(valid, numerator / jnp.where(valid, denominator, 1.0), default)


def safe_sqrt(u, valid=None):
    """`sqrt(u)` where `valid` (default: `u > 0`; a narrower mask must imply it), else 0,
    with a finite gradient at and below zero."""
    valid = u > 0.0 if valid is None else valid
    return jnp.where(valid, jnp.sqrt(jnp.where(valid, u, 1.0)), 0.0)


def safe_norm(x, y):
    """`sqrt(x^2 + y^2)`, 0 at the origin with a finite (zero) gradient there."""
    return safe_sqrt(x**2 + y**2)
