"""Vehicle simulations with diffrax (paper §7.2): scenarios, chunked integration that
streams results to disk, and the `wr.simulate` entry point."""

from ._config import (
    load_scenario,
    scenario_names,
    scenario_template,
    validate_scenario,
    with_values,
)
from ._output import NonFiniteResultError, ResultsWriter, check_output_dir, read_results
from ._plots import plot_results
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
    "NonFiniteResultError",
    "ResultsWriter",
    "check_output_dir",
    "load_scenario",
    "plot_results",
    "read_results",
    "scenario_names",
    "scenario_template",
    "validate_scenario",
    "with_values",
]
