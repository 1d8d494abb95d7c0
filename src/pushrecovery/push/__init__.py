"""Pushes: force profiles and their application to a body."""

from pushrecovery.push.profile import PROFILES, ForceSeries, Profile, read_force_series
from pushrecovery.push.push import Push, PushConfig, apply_push, direction_vector, resolve_push

__all__ = [
    "PROFILES",
    "ForceSeries",
    "Profile",
    "Push",
    "PushConfig",
    "apply_push",
    "direction_vector",
    "read_force_series",
    "resolve_push",
]
