"""Multibody models of the paper's §7.2: rigid bodies in track-following coordinates,
linear spring-damper suspension elements, gravity and wheel-rail contact; wheelset, bogie
and vehicle assemblies with the ML95 parameters of Tab. 4."""

from ._parameters import VehicleParameters

__all__ = ["VehicleParameters"]
