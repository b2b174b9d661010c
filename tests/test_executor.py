"""rl.Executor: the controller in a loop the caller owns, checked with the caller's own MuJoCo
kinematics (never with what the controller believes)."""

import importlib.util
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

import reactive_lang as rl

ROOT = Path(__file__).resolve().parents[1]
HOME = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


def _example():
    spec = importlib.util.spec_from_file_location("own_loop", ROOT / "examples" / "own_loop.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_own_loop_example_keeps_the_wall_rests_on_it_and_ends_blocked():
    example = _example()
    r = example.main()
    assert r["max_tcp_x"] <= example.WALL_X + 1e-3  # MuJoCo's tcp site never crossed x = 0.5
    assert abs(r["final_tcp_x"] - example.WALL_X) <= 3e-3  # and rests on the wall
    assert r["status"] == "failed" and r["statement"] == "blocked" and "wall_tcp_x<=0.5" in r["reason"]


class _Plant:
    """A plain MuJoCo model of the default arm with a joint PD, stepped at 1 ms."""

    def __init__(self, dt=0.004):
        self.model = mujoco.MjModel.from_xml_path(str(rl.ARM_MJCF))
        self.model.opt.timestep = dt / 4
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = HOME
        mujoco.mj_forward(self.model, self.data)
        mass = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, mass)
        w = 2 * math.pi * 10.0
        self.kp, self.kd = np.diag(mass) * w * w, np.diag(mass) * 2 * w
        self.limit = self.model.actuator_ctrlrange[:, 1]
        self.tcp = self.model.site("tcp").id

    def apply(self, cmd, force=None):
        self.applied = np.zeros(7)
        for _ in range(4):
            if force is not None:
                self.data.xfrc_applied[self.model.body("hand").id, :3] = force(self.data.time)
            u = cmd.tau + self.kp * (cmd.q_next - self.data.qpos) + self.kd * (cmd.qd_next - self.data.qvel)
            self.data.ctrl[:] = np.clip(u, -self.limit, self.limit)
            mujoco.mj_step(self.model, self.data)
            self.applied += self.data.actuator_force / 4

    @property
    def tcp_pos(self):
        return self.data.site_xpos[self.tcp].copy()


def _drive(ex, plant, seconds=15.0, force=None, motors=False):
    path = []
    while not ex.done and plant.data.time < seconds:
        extra = {"tau_applied": plant.applied} if motors and hasattr(plant, "applied") else {}
        plant.apply(ex.step(plant.data.qpos.copy(), plant.data.qvel.copy(), t=plant.data.time, **extra), force)
        path.append(plant.tcp_pos)
    return np.array(path)


def test_a_reachable_target_completes_at_the_target_in_the_callers_kinematics():
    target = np.array([0.45, 0.12, 0.35])
    ex = rl.Executor(rl.compile(f"MoveTo pose({target[0]}, {target[1]}, {target[2]}); Wait 0.2s;"))
    plant = _Plant()
    _drive(ex, plant)
    assert ex.done and ex.status == "completed", ex.reason
    assert np.linalg.norm(plant.tcp_pos - target) < 2e-3
    assert [s["status"] for s in ex.statements] == ["completed", "completed"]
    # after the end it holds still: the command is the measured position at rest
    cmd = rl.Executor(rl.compile("Wait 0.01s;"))
    for k in range(10):
        c = cmd.step(HOME, np.zeros(7), t=0.004 * k)
        if cmd.done:
            break
    assert cmd.done and c.status == "DONE" and np.array_equal(c.q_next, HOME) and not np.any(c.qd_next)


def test_compliance_without_tau_ext_yields_through_the_observer():
    """A 15 N push on a compliant Wait: with no tau_ext the momentum observer estimates the force
    from q, qd and the motors' torque, and the arm gives way as the admittance prescribes (a stiff
    Wait does not; without the motors' torque the estimate misses the caller's PD and the arm
    yields less, but still more than a stiff one)."""
    def push(t):
        return np.array([0.0, 15.0, 0.0]) if 0.3 <= t < 1.0 else np.zeros(3)

    moved = {}
    for name, mod, motors in (("compliant", "\\compliant-behaviour", True), ("stiff", "", True),
                              ("compliant, commanded tau", "\\compliant-behaviour", False)):
        ex = rl.Executor(rl.compile(f"Wait 1.5s {'with ' + mod if mod else ''};"))
        plant = _Plant()
        start = plant.tcp_pos
        path = _drive(ex, plant, seconds=3.0, force=push, motors=motors)
        moved[name] = float(np.max(np.abs(path[:, 1] - start[1])))
    assert moved["compliant"] > 0.1 and moved["stiff"] < 0.01, moved
    assert moved["stiff"] < moved["compliant, commanded tau"] < moved["compliant"], moved


def test_visibility_without_features_is_a_located_program_error():
    ex = rl.Executor(rl.compile("Wait 0.1s;\nMoveTo pose(0.4, 0.0, 0.3) with \\visibility;"))
    with pytest.raises(rl.ProgramError) as err:
        for k in range(200):
            ex.step(HOME, np.zeros(7), t=0.004 * k)
    (line, col, message, hint), = err.value.diagnostics
    assert line == 2 and "features" in message and "features=" in hint
    assert ex.done and ex.status == "failed"


def test_bad_measurements_are_refused_with_the_argument_named():
    ex = rl.Executor(rl.compile("Wait 1s;"))
    with pytest.raises(ValueError, match="q must have shape"):
        ex.step(np.zeros(6), np.zeros(7))
    with pytest.raises(ValueError, match="qd must be finite"):
        ex.step(HOME, np.full(7, np.nan))
    ex.step(HOME, np.zeros(7), t=0.1)
    with pytest.raises(ValueError, match="increasing"):
        ex.step(HOME, np.zeros(7), t=0.1)
    with pytest.raises(ValueError, match="dt must be"):
        rl.Executor(rl.compile("Wait 1s;"), dt=0.5)
    with pytest.raises(rl.RobotError):
        rl.Executor(rl.compile("Wait 1s;"), robot="no-such-arm")
