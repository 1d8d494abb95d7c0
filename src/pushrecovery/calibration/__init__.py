"""Model-stage calibration: the cost over measured trials and its optimisation (PSO, CMA-ES).

See :mod:`pushrecovery.calibration.cost` for the cost and the evaluators, and
:mod:`pushrecovery.calibration.optimize` for :func:`calibrate`.
"""

from __future__ import annotations

from pushrecovery.calibration.cost import (
    CostWeights,
    DaskEvaluator,
    LocalEvaluator,
    particle_costs,
    simulate_task,
    simulate_tasks,
    trial_cost,
)
from pushrecovery.calibration.optimize import REFERENCE_PSO_OPTIONS, CalibrationResult, calibrate, write_history_plot

__all__ = [
    "REFERENCE_PSO_OPTIONS",
    "CalibrationResult",
    "CostWeights",
    "DaskEvaluator",
    "LocalEvaluator",
    "calibrate",
    "particle_costs",
    "simulate_task",
    "simulate_tasks",
    "trial_cost",
    "write_history_plot",
]
