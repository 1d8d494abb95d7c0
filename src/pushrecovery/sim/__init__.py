"""The simulation loop, its recording and its summary."""

from pushrecovery.sim.config import SimConfig
from pushrecovery.sim.recording import Recording
from pushrecovery.sim.simulation import RunEvents, Simulation

__all__ = ["Recording", "RunEvents", "SimConfig", "Simulation"]
