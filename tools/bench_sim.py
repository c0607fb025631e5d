"""Micro-benchmark: cost of one 1 ms control cycle of the simulated LWR 4+ (prints figures).

Measures ``World.step`` (physics substeps, the end-of-cycle ``mj_forward`` and all
measurements) with the default parameters and ``config/scene.yaml``, in three phases: free
motion, pressing on the phantom (contacts active), braked; and ``FriLink`` per-cycle work.
A figure to compare against the 1 ms budget, not a timed test.

Usage: ``python -m tools.bench_sim [--cycles N]`` (``source env.sh`` first; it measures the
installed lwr_sim).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from lwr_sim.fri import FriLink
from lwr_sim.scene import Pose, load_scene
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import World

ROOT = Path(__file__).resolve().parents[1]


def percentiles_us(samples_ns: list[int]) -> str:
    us = np.asarray(samples_ns, dtype=float) / 1e3
    p50, p99 = np.percentile(us, [50.0, 99.0])
    return f"p50 {p50:7.1f} us   p99 {p99:7.1f} us   max {us.max():8.1f} us   (n={us.size})"


def timed(cycles: int, body: Callable[[int], object]) -> list[int]:
    samples = []
    for k in range(cycles):
        start = time.perf_counter_ns()
        body(k)
        samples.append(time.perf_counter_ns() - start)
    return samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000, help="cycles per phase")
    args = parser.parse_args()

    params = SimParameters()
    world = World(params, load_scene(ROOT / "config" / "scene.yaml"))
    zero = np.zeros(len(world.joint_names))
    print(f"mujoco {mujoco.__version__}, integrator {params.integrator}, "
          f"{params.physics_substeps} substep(s) of {world.timestep * 1e3:.3f} ms, "
          f"scene {world.scene.source}")

    world.reset()
    for _ in range(200):  # warm-up
        world.step(zero)
    print("free motion (gravity by robot)  ", percentiles_us(timed(args.cycles,
                                                                   lambda _: world.step(zero))))

    tool = world.reset().tool_position
    world.set_phantom_pose(Pose(xyz=(float(tool[0]) + 0.17, float(tool[1]), float(tool[2]))))
    m, d = world.model, world.data
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "lwr_tool")
    dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in world.joint_names]
    jacp = np.zeros((3, m.nv))
    damping = np.array([4.0, 4.0, 2.0, 2.0, 0.5, 0.2, 0.1])
    contacts = []

    def press(_: int) -> None:
        mujoco.mj_jacSite(m, d, jacp, None, site)
        qd = d.qvel[dofs]
        result = world.step(jacp[:, dofs].T @ np.array([20.0, 0.0, 0.0]) - damping * qd)
        contacts.append(result.robot_contacts)

    press_ns = timed(args.cycles, press)
    share = np.mean(np.asarray(contacts) > 0)
    print(f"pressing on phantom ({share:4.0%} in contact)", percentiles_us(press_ns))
    print("braked                          ", percentiles_us(
        timed(args.cycles, lambda _: world.step(zero, braking=True))))

    link = FriLink(params, world.joint_limits)

    def fri_cycle(k: int) -> None:
        now = k * params.cycle_time
        link.state_sent(k, now)
        link.on_command(k, zero, now + 1e-4)
        link.tick(now + params.cycle_time)

    print("FriLink state+command+tick      ", percentiles_us(timed(args.cycles, fri_cycle)))


if __name__ == "__main__":
    main()
