"""CoM trajectory change when the physics step is halved (the timestep choice).

python benchmarks/timestep_convergence.py
"""

from __future__ import annotations

import numpy as np

from pushrecovery import BodyConfig, PhysicsConfig, PushConfig, Scenario, SimConfig, simulate


def com(dt: float, angle: float, force: float, controller: str) -> np.ndarray:
    scen = Scenario(
        body=BodyConfig(1.70, 70.0),
        push=PushConfig(force=force, duration=0.4, angle=angle, profile="triangle"),
        sim=SimConfig(duration=4.0, control_period=0.005),
        physics=PhysicsConfig(timestep=dt),
        controller=controller,
    )
    return simulate(scen).recording.com


def main() -> None:
    for controller in ("standing", "recovery"):
        for angle, force in ((90.0, 120.0), (45.0, 120.0), (0.0, 60.0), (0.0, 120.0)):
            a, b, c = (com(dt, angle, force, controller) for dt in (0.0025, 0.001, 0.0005))
            n = min(len(a), len(b), len(c))
            print(
                f"{controller:9s} {force:5.0f} N at {angle:4.0f} deg: max |dCoM| 2.5->1 ms "
                f"{np.abs(a[:n] - b[:n]).max() * 1e3:6.2f} mm, 1->0.5 ms {np.abs(b[:n] - c[:n]).max() * 1e3:6.2f} mm"
            )


if __name__ == "__main__":
    main()
