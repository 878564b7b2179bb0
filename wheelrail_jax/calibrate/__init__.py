"""Gradient-based identification of model parameters (least squares with optax):
bounded parameters by reparametrisation, Levenberg-Marquardt or any optax optimiser,
standard errors from the Gauss-Newton curvature, `calibration.json` and `fit.png`;
against static contact quantities (`calibrate_static`) or a simulated time history
(`calibrate_simulation`)."""

from ._core import Calibration, calibrate, plot_fit
from ._optim import LMState, levenberg_marquardt
from ._params import KNOWN_PARAMETERS, Parameter, parameter
from ._simulate import (
    SIMULATION_PARAMETERS,
    TimeSeriesData,
    calibrate_simulation,
    read_time_series,
    simulation_model_values,
)
from ._static import (
    PARAMETERS,
    QUANTITIES,
    StaticData,
    calibrate_static,
    read_static_data,
    static_model_values,
    static_residuals,
)

__all__ = [
    "Calibration",
    "calibrate",
    "plot_fit",
    "LMState",
    "levenberg_marquardt",
    "KNOWN_PARAMETERS",
    "Parameter",
    "parameter",
    "SIMULATION_PARAMETERS",
    "TimeSeriesData",
    "calibrate_simulation",
    "read_time_series",
    "simulation_model_values",
    "PARAMETERS",
    "QUANTITIES",
    "StaticData",
    "calibrate_static",
    "read_static_data",
    "static_model_values",
    "static_residuals",
]
