"""Balance measures (paper eqs. 2-5) as pure functions of the recorded state."""

from pushrecovery.balance.readouts import com_position, com_velocity, omega0, xcom
from pushrecovery.balance.support import BalanceMeasures, balance_measures, convex_hull, ray_exit

__all__ = [
    "BalanceMeasures",
    "balance_measures",
    "com_position",
    "com_velocity",
    "convex_hull",
    "omega0",
    "ray_exit",
    "xcom",
]
