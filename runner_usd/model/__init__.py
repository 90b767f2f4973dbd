"""The running model of the paper's §3: hopper (eq 1–4), legs (eq 5–8), balance (eq 9–13).

It knows nothing of USD, rendering, Dask or the command line.
"""

from .simulate import (
    DEFAULT_H,
    FIT_ANGLES,
    MAX_CYCLE_PERIOD,
    MIN_CYCLE_PERIOD,
    REASONS,
    Simulation,
    simulate,
)

__all__ = ["simulate", "Simulation", "REASONS", "FIT_ANGLES", "DEFAULT_H", "MAX_CYCLE_PERIOD",
           "MIN_CYCLE_PERIOD"]
