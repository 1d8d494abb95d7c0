"""Outcome of the recovery controller over push force and direction, and body sizes.

    python benchmarks/recovery_robustness.py

0.75 s triangular pushes, 5 s runs. Each cell: outcome, number of steps, and "R" when the
horizontal CoM speed settled below the rest speed before the end.
"""

from __future__ import annotations

from pushrecovery import BodyConfig, PushConfig, Scenario, SimConfig, simulate


def cell(force: float, angle: float, height: float = 1.70, mass: float = 70.0) -> str:
    s = simulate(
        Scenario(
            body=BodyConfig(height, mass),
            push=PushConfig(force=force, duration=0.75, angle=angle),
            sim=SimConfig(duration=5.0),
        )
    ).summary
    return f"{s['outcome']}{s['n_steps']}{'R' if s['time_to_rest_s'] is not None else ''}"


def main() -> None:
    forces = (80, 90, 95, 100, 105, 110, 120)
    print("angle  " + "  ".join(f"{f:>9d} N" for f in forces))
    for angle in (90.0, 45.0, 0.0):
        print(f"{angle:5.0f}  " + "  ".join(f"{cell(f, angle):>11s}" for f in forces))
    sizes = ((1.55, 50.0), (1.55, 100.0), (1.95, 50.0), (1.95, 100.0))
    print("100 N from behind: " + ", ".join(f"{h} m/{m:g} kg {cell(100.0, 90.0, h, m)}" for h, m in sizes))


if __name__ == "__main__":
    main()
