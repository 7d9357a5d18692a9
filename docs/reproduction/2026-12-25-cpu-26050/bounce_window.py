"""How long must a fast touchdown keep the drawn restitution for the robot to rebound as with it always on? The
robot dropped on a plane with only the feet's restitution randomized (held at e), for ``restitution_bounce_steps``
K = none (the drawn solref on every contact), 1, 2, 3, 6; per (e, K): how the base stands before the drop, how far it
sinks after the touchdown, how high it rebounds, and whether the robot falls.

    PYTHONPATH=. python docs/reproduction/2026-12-25-cpu-26050/bounce_window.py [DROP_M]

Stiff joints (4x kp, 2x kd) and zero actions hold the default pose, as in tests/test_rough.py's bounce test; one
env per row, the dev box CPU. A throwaway probe (thirty-fifth session), not a test.
"""

from __future__ import annotations

import sys

import torch

import tron1_env

TERMS = ["link_mass_scale", "payload_mass", "base_com_offset", "friction", "kp_scale", "kd_scale", "motor_strength"]
STIFF = {"robot.kp": [k * 4 for k in [100.0, 100.0, 150.0, 45.0] * 2],
         "robot.kd": [k * 2 for k in [1.5, 1.5, 1.5, 0.8] * 2]}
SETTLE, AFTER = 40, 40  # policy steps standing, then after the drop


def drop_test(e: float, steps: int | None, drop: float) -> dict[str, float]:
    env = tron1_env.make("tron1_rough", num_envs=1, device="cpu", **{"terrain.type": "plane", "push.enabled": False,
                         "robot.reset_joint_pos_noise": 0.0, "robot.reset_base_vel_noise": 0.0},
                         **{f"domain_rand.{t}": None for t in TERMS}, **STIFF,
                         **{"domain_rand.restitution": [e, e], "domain_rand.restitution_bounce_steps": steps})
    stand_vz = []
    for i in range(SETTLE):
        env.step(torch.zeros(1, 8))
        if i >= SETTLE // 2:
            stand_vz.append(env.sim.qvel[0, 2].abs().item())
    standing = env.sim.qpos[0, 2].item()
    dist = env.sim.data.contact.dist.numpy()[: int(env.sim.data.nacon.numpy()[0])]
    depth = (-dist).max(initial=0.0)  # the deepest contact's penetration
    env.sim.qpos[:, 2] += drop
    env.sim.qvel.zero_()
    heights, landed, fell = [], False, False
    for _ in range(AFTER):
        env.step(torch.zeros(1, 8))
        fell |= bool(env.episode_length_buf[0] == 0)  # the episode ended and restarted
        landed |= bool(env.contacts[0].any())
        if landed and not fell:
            heights.append(env.sim.qpos[0, 2].item() - standing)
    lowest = min(range(len(heights)), key=heights.__getitem__)  # before the fall, where it falls
    return {"standing": standing, "depth": depth, "stand_vz": sum(stand_vz) / len(stand_vz), "sink": -heights[lowest],
            "rebound": max(heights[lowest:]), "fell": fell}


def main() -> None:
    drop = float(sys.argv[1]) if len(sys.argv) > 1 else 0.15
    print(f"Dropped from {drop * 100:.0f} cm above standing (touchdown at ~{(2 * 9.81 * drop) ** 0.5:.1f} m/s). Per "
          "cell: the base's standing height against e = 0's (mm), how deep its soles are in the ground (the deepest "
          "contact, mm) and its mean |vz| standing (m/s), before the drop; "
          "after it, how far the base sinks below its standing height and how high it then rebounds above it (cm), "
          "or that the robot falls (its episode ends)\n")
    ks = [None, 1, 2, 3, 6]
    print("| e | " + " | ".join(f"K = {k or 'none'}" for k in ks) + " |")
    print("|---|" + "---|" * len(ks))
    reference = None
    for e in (0.0, 0.25, 0.5):
        cells = [drop_test(e, k, drop) for k in ks]
        reference = reference or cells[0]["standing"]
        print(f"| {e} | " + " | ".join(
            f"{(c['standing'] - reference) * 1000:+.0f} mm, {c['depth'] * 1000:.1f} mm, {c['stand_vz']:.3f}; "
            + ("falls" if c["fell"] else f"sinks {c['sink'] * 100:.1f}, rebounds {c['rebound'] * 100:.1f}")
            for c in cells) + " |")


if __name__ == "__main__":
    main()
