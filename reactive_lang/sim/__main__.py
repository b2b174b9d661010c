"""``python -m reactive_lang.sim``: hold the scenario's start pose under gravity and report drift."""

from __future__ import annotations

import argparse

import numpy as np

from reactive_lang.robot.model import RobotModel
from reactive_lang.sim.scenario import ScenarioError, load_scenario
from reactive_lang.sim.world import World


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m reactive_lang.sim", description=__doc__)
    ap.add_argument("--scenario", help="scenario TOML (default: built-in)")
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated time [s]")
    args = ap.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"error: {exc}")
        return 2
    world, robot = World(scenario), RobotModel()
    q0 = scenario.start_posture(robot.spec.home)
    start = world.state()
    for _ in range(int(args.seconds / scenario.control_dt)):
        st = world.state()
        world.step(q0, np.zeros(7), np.zeros(7), robot.inverse_dynamics(st.q, np.zeros(7), np.zeros(7)))
    end = world.state()
    print(f"held pose for {end.t:.2f} s ({scenario.axis_mode} mode): "
          f"TCP drift {1e3 * np.linalg.norm(end.tcp_pos - start.tcp_pos):.4f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
