"""Vehicle simulations with diffrax (paper §7.2): scenarios, chunked integration that
streams results to disk, and the `wr.simulate` entry point.

The package is callable: `wr.simulate(scenario, out_dir=..., progress=True)` is
`wr.simulate.simulate(...)` (see `simulate` for the arguments).
"""

import sys as _sys
import types as _types

from ._config import (
    load_scenario,
    scenario_names,
    scenario_template,
    validate_scenario,
    with_values,
)
from ._output import NonFiniteResultError, ResultsWriter, check_output_dir, read_results
from ._plots import plot_results
from ._run import SimulationResult, build_model, initial_state, output_columns, simulate, solve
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
    "SimulationResult",
    "build_model",
    "initial_state",
    "output_columns",
    "simulate",
    "solve",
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


class _CallableModule(_types.ModuleType):
    def __call__(self, *args, **kwargs):
        return simulate(*args, **kwargs)


_sys.modules[__name__].__class__ = _CallableModule
