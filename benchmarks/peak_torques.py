"""Peak lower-limb joint torques for the trials' intensity medians vs human maxima.

    python benchmarks/peak_torques.py

Pushes from behind with the median peak force and impulse of the low / medium / high
intensity trials (53 / 67 / 86 N, 14 / 22 / 33 N·s; a triangle, so duration =
2 · impulse / peak), 1.70 m / 70 kg. Human maxima: Anderson et al. (2007) peak torque
C1 · m · g · h (young men), the joints' torque limits in the model.
"""

from __future__ import annotations

from pushrecovery import BodyConfig, PushConfig, Scenario, SimConfig, simulate
from pushrecovery.body.joints import DOF_NAMES, DOFS

MEDIANS = {"low": (53.0, 14.0), "medium": (67.0, 22.0), "high": (86.0, 33.0)}
JOINTS = ("hip_{s}_flex", "knee_{s}_flex", "ankle_{s}_flex")


def main() -> None:
    body = BodyConfig(1.70, 70.0)
    mgh = body.mass * 9.81 * body.height
    print(f"{'push':8s} {'outcome':8s} " + " ".join(f"{j.format(s='*'):>26s}" for j in JOINTS))
    for name, (peak, impulse) in MEDIANS.items():
        r = simulate(
            Scenario(
                body=body,
                push=PushConfig(force=peak, duration=2 * impulse / peak, angle=90.0),
                sim=SimConfig(duration=5.0),
            )
        )
        cells = []
        for j in JOINTS:
            idx = [DOF_NAMES.index(j.format(s=s)) for s in ("r", "l")]
            tau = r.recording.torque[:, idx]
            lo, hi = DOFS[idx[0]].torque
            cells.append(f"{tau.min():7.1f}/{tau.max():6.1f} ({lo * mgh:5.0f}/{hi * mgh:4.0f})")
        print(f"{name:8s} {r.summary['outcome']:8s} " + " ".join(f"{c:>26s}" for c in cells))
    print("cells: min/max applied torque [N·m] (human limit: extension or plantarflexion / flexion or dorsiflexion)")


if __name__ == "__main__":
    main()
