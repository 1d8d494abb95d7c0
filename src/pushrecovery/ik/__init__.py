"""Inverse kinematics of the legs (paper Fig. 6)."""

from pushrecovery.ik.leg import LegGeometry, LegIK, leg_ik

__all__ = ["LegGeometry", "LegIK", "leg_ik"]
