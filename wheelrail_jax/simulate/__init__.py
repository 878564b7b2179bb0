"""Vehicle simulations with diffrax (paper §7.2): scenarios, chunked integration that
streams results to disk, and the `wr.simulate` entry point."""

from ._scenario import (
    ContactConfig,
    InitialConditions,
    ModelKind,
    Scenario,
    SolverConfig,
    SolverName,
    TrackConfig,
    TrackKind,
    WheelConfig,
)

__all__ = [
    "ContactConfig",
    "InitialConditions",
    "ModelKind",
    "Scenario",
    "SolverConfig",
    "SolverName",
    "TrackConfig",
    "TrackKind",
    "WheelConfig",
]
