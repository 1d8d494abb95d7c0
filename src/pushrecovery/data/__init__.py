"""The human push trials: reading the measured table and series, and turning trials into scenarios.

The data itself is third-party human-subject data and is never part of this repository:
it is read from :func:`default_data_dir` (``$PUSHRECOVERY_DATA``, or
``../shared/data/push-trials`` next to the repository) or from a path the user gives.
"""

from pushrecovery.data.scenario import power_sine_exponent, power_sine_profile, trial_push, trial_scenario
from pushrecovery.data.series import attach_series
from pushrecovery.data.trials import (
    Trial,
    default_data_dir,
    find_trial,
    load_series,
    load_trials,
    stratified_sample,
    subject_split,
    trial_id,
)

__all__ = [
    "Trial",
    "attach_series",
    "default_data_dir",
    "find_trial",
    "load_series",
    "load_trials",
    "power_sine_exponent",
    "power_sine_profile",
    "stratified_sample",
    "subject_split",
    "trial_id",
    "trial_push",
    "trial_scenario",
]
