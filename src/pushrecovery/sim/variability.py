"""Trial-to-trial variability: sensory and motor noise, reproducible from a seed.

The paper's simulator is deterministic: one push gives one answer, while the same
person pushed the same way steps on one trial and not on the next (in the shared trials
the same subject and push level often give both outcomes). Two noise sources of the
human motor-control literature make the simulated person variable too, both off by
default (the calibrated, deterministic model):

* **Sensory noise** — the controller perceives the horizontal CoM position and velocity
  with an error (vestibular and proprioceptive estimates are noisy): every balance
  measure, the step trigger and the foot target act on the perceived state. The true
  state drives the physics.
* **Motor noise** — signal-dependent joint-torque noise (Harris & Wolpert 1998: the
  standard deviation grows with the torque): on actuator k,

      tau_noise_k = torque_noise · |tau_k| · xi_k,

  with tau_k the joint's torque of the previous physics step, added to the command's
  feed-forward torque; the actuator's torque limit still clamps the sum. It is a joint
  torque like any other (nothing acts on the free root).

Each error follows an Ornstein-Uhlenbeck process of stationary standard deviation
sigma and correlation time tau_c (exact discretisation at the control period dt,
started from its stationary distribution):

    x_{k+1} = a x_k + sigma sqrt(1 - a^2) n_k,   a = exp(-dt / tau_c),   n_k ~ N(0, 1)

(xi_k above is such a process with sigma = 1). All numbers come from one
``numpy.random.default_rng(seed)`` drawn in a fixed order, so a seed gives the same run
on any machine; different seeds give the spread of outcomes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pushrecovery.errors import PushRecoveryError, check_int, check_range, check_real, plain_scalars

#: Largest seed [-]: 2**32 - 1, the range of numpy's legacy seeding (which the particle
#: swarm uses), the same for every seed the package takes.
MAX_SEED = 2**32 - 1


@dataclass(frozen=True)
class Variability:
    """Noise of one run (all zero: the deterministic model).

    Attributes:
        seed: seed of the run's random numbers (an integer >= 0).
        velocity_noise: standard deviation of the perceived horizontal CoM velocity's
            error, per axis [m/s].
        position_noise: standard deviation of the perceived horizontal CoM position's
            error, per axis [m].
        torque_noise: signal-dependent motor noise: standard deviation of a joint's
            torque noise as a fraction of its torque [-].
        noise_time: correlation time tau_c of every noise process [s].
    """

    seed: int = 0
    velocity_noise: float = 0.0
    position_noise: float = 0.0
    torque_noise: float = 0.0
    noise_time: float = 0.1

    def __post_init__(self) -> None:
        plain_scalars(self)
        check_int(f"variability seed = {self.seed!r}", self.seed, 0, MAX_SEED)
        for name in ("velocity_noise", "position_noise", "torque_noise", "noise_time"):
            check_real(f"variability {name}", getattr(self, name))
        check_range("velocity noise", self.velocity_noise, 0.0, 1.0, unit="m/s")
        check_range("position noise", self.position_noise, 0.0, 0.2, unit="m")
        check_range("torque noise", self.torque_noise, 0.0, 1.0)
        check_range("noise correlation time", self.noise_time, 0.0, 10.0, unit="s", lo_open=True)

    @property
    def senses(self) -> bool:
        """Whether the perceived CoM state is noisy."""
        return self.velocity_noise > 0.0 or self.position_noise > 0.0

    @property
    def active(self) -> bool:
        """Whether any noise is on."""
        return self.senses or self.torque_noise > 0.0


def check_repeats(repeats: int, variability: Variability | None) -> int:
    """Check a number of runs per case: an integer 1-10000, more than one only with noise,
    and repeat r's seed (``variability.seed + r``) a seed too (at most :data:`MAX_SEED`)."""
    repeats = check_int(f"repeats = {repeats!r}", repeats, 1, 10000)  # a numpy integer too
    if repeats > 1 and (variability is None or not variability.active):
        raise PushRecoveryError(
            f"repeats = {repeats} without noise would repeat identical runs: "
            "give --velocity-noise, --position-noise or --torque-noise"
        )
    if variability is not None and variability.seed + repeats - 1 > MAX_SEED:
        raise PushRecoveryError(
            f"repeats = {repeats} from seed {variability.seed}: the last run's seed would be "
            f"{variability.seed + repeats - 1}, above the largest seed {MAX_SEED}; give a seed of at most "
            f"{MAX_SEED - repeats + 1}"
        )
    return repeats


class OUNoise:
    """``n`` independent Ornstein-Uhlenbeck processes of standard deviation ``sigma``.

    ``sample()`` advances them by ``dt`` and returns the new (n,) values; the first
    call returns a draw from the stationary distribution.
    """

    def __init__(self, rng: np.random.Generator, n: int, sigma: float, dt: float, tau: float) -> None:
        self.rng = rng
        self.sigma = float(sigma)
        self.a = math.exp(-dt / tau)
        self.b = self.sigma * math.sqrt(1.0 - self.a * self.a)
        self.x: np.ndarray | None = None
        self.n = n

    def sample(self) -> np.ndarray:
        z = self.rng.standard_normal(self.n)
        if self.x is None:
            self.x = self.sigma * z
        else:
            self.x = self.a * self.x + self.b * z
        return self.x


class PerceptionNoise:
    """Adds the sensory errors to the CoM position and velocity a controller reads.

    ``apply(com, vel)`` changes the horizontal components of both arrays in place,
    advancing the processes by one control tick.
    """

    def __init__(self, rng: np.random.Generator, v: Variability, dt: float) -> None:
        self.pos = OUNoise(rng, 2, v.position_noise, dt, v.noise_time)
        self.vel = OUNoise(rng, 2, v.velocity_noise, dt, v.noise_time)

    def apply(self, com: np.ndarray, vel: np.ndarray) -> None:
        com[:2] += self.pos.sample()
        vel[:2] += self.vel.sample()


class MotorNoise:
    """Signal-dependent joint-torque noise, one process per actuator."""

    def __init__(self, rng: np.random.Generator, v: Variability, n_actuators: int, dt: float) -> None:
        self.scale = v.torque_noise
        self.unit = OUNoise(rng, n_actuators, 1.0, dt, v.noise_time)

    def torques(self, last_torque: np.ndarray) -> np.ndarray:
        """(n,) noise torques [N·m] for the actuators' previous torques ``last_torque``."""
        return self.scale * np.abs(last_torque) * self.unit.sample()
