"""Balance measures (paper eqs. 2-5) as pure functions of the recorded state."""

from pushrecovery.balance.readouts import com_position, com_velocity, omega0, xcom

__all__ = ["com_position", "com_velocity", "omega0", "xcom"]
