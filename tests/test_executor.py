"""rl.Executor: the controller in a loop the caller owns, checked with the caller's own MuJoCo
kinematics (never with what the controller believes)."""

import importlib.util
import math
from pathlib import Path

from reactive_lang.mjgl import mujoco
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
        self.data.qpos[:7] = HOME  # the arm's joints; the fingers (7, 8) held at the start opening
        self.data.qpos[7:9] = self.data.ctrl[7:9] = 0.022
        mujoco.mj_forward(self.model, self.data)
        mass = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, mass)
        w = 2 * math.pi * 10.0
        self.kp, self.kd = np.diag(mass)[:7] * w * w, np.diag(mass)[:7] * 2 * w
        self.limit = self.model.actuator_ctrlrange[:7, 1]
        self.tcp = self.model.site("tcp").id

    def apply(self, cmd, force=None):
        self.applied = np.zeros(7)
        for _ in range(4):
            if force is not None:
                self.data.xfrc_applied[self.model.body("hand").id, :3] = force(self.data.time)
            u = cmd.tau + self.kp * (cmd.q_next - self.data.qpos[:7]) + self.kd * (cmd.qd_next - self.data.qvel[:7])
            self.data.ctrl[:7] = np.clip(u, -self.limit, self.limit)
            mujoco.mj_step(self.model, self.data)
            self.applied += self.data.actuator_force[:7] / 4

    @property
    def tcp_pos(self):
        return self.data.site_xpos[self.tcp].copy()


def _drive(ex, plant, seconds=15.0, force=None, motors=False):
    path = []
    while not ex.done and plant.data.time < seconds:
        extra = {"tau_applied": plant.applied} if motors and hasattr(plant, "applied") else {}
        plant.apply(ex.step(plant.data.qpos[:7].copy(), plant.data.qvel[:7].copy(), t=plant.data.time, **extra),
                    force)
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


def _own_loop(program, push, motors, reference, seconds=8.0, after_s=0.0):
    """A plain-MuJoCo own loop at 1 ms, 4 sub-steps per command, a 10 Hz joint PD; ``push`` (3,)
    [N] on the hand over [0.5, 2.0) s.  ``reference``: ``command`` (the command's constant-
    acceleration segment, as examples/own_loop.py) or ``measured`` (that segment restarted from the
    measured state every period: it holds no position against a push).  ``motors``: what the
    executor is given as tau_applied: ``instant`` (data.qfrc_actuator after the sub-steps, as
    MuJoCo reports it), ``steps`` (its value at each sub-step, (4, 7)) or ``zeros`` (a wrong
    input).  ``after_s``: the loop goes on that long [s] once the executor is done, applying its
    last command (as a loop that keeps running would).  Returns the executor, the TCP's path
    (K, 3) [m] and the largest |q̇| / qd_max at each physics step (K,), both from MuJoCo, and the
    times of the physics steps (K,) [s]."""
    model = mujoco.MjModel.from_xml_path(str(rl.ARM_MJCF))
    model.opt.timestep = 0.001
    data = mujoco.MjData(model)
    data.qpos[:7] = HOME  # the arm's joints; the fingers (7, 8) held at the start opening
    data.qpos[7:9] = data.ctrl[7:9] = 0.022
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    w = 2 * math.pi * 10.0
    kp, kd = np.diag(mass)[:7] * w * w, np.diag(mass)[:7] * 2 * w
    limit, tcp, hand = model.actuator_ctrlrange[:7, 1], model.site("tcp").id, model.body("hand").id
    ex = rl.Executor(rl.compile(program))
    qd_max = ex.spec.limits.qd_max
    steps, path, speed, times = np.zeros((4, 7)), [], [], []
    done_at = None
    while data.time < seconds and (done_at is None or data.time < done_at + after_s):
        if not ex.done:
            given = {"steps": steps, "zeros": np.zeros(7)}.get(motors, data.qfrc_actuator[:7].copy())
            cmd = ex.step(data.qpos[:7].copy(), data.qvel[:7].copy(), t=data.time, tau_applied=given)
        elif done_at is None:
            done_at = data.time
        q0, qd0 = data.qpos[:7].copy(), data.qvel[:7].copy()
        for k in range(4):
            s, rem = (k + 1) * 0.001, 0.003 - k * 0.001
            if reference == "command":
                q_ref, qd_ref = cmd.q_next - cmd.qd_next * rem + 0.5 * cmd.u * rem * rem, cmd.qd_next - cmd.u * rem
            else:
                q_ref, qd_ref = (q0 + qd0 * s + 0.5 * cmd.u * s * s, qd0 + cmd.u * s) if k < 3 else (cmd.q_next,
                                                                                                    cmd.qd_next)
            data.xfrc_applied[hand, :3] = push if 0.5 <= data.time < 2.0 else 0.0
            data.ctrl[:7] = np.clip(cmd.tau + kp * (q_ref - data.qpos[:7]) + kd * (qd_ref - data.qvel[:7]),
                                    -limit, limit)
            mujoco.mj_step(model, data)
            steps[k] = data.qfrc_actuator[:7]
            path.append(data.site_xpos[tcp].copy())
            speed.append(float(np.max(np.abs(data.qvel[:7]) / qd_max)))
            times.append(data.time)
    return ex, np.array(path), np.array(speed), np.array(times)


def test_a_measured_motion_that_leaves_the_command_ends_in_a_safe_stop_not_a_fling():
    """The own loop of issue 23: a PD whose reference restarts from the measured state (it holds no
    position), MuJoCo's instantaneous qfrc_actuator as tau_applied, a compliant Wait, 25 N upwards
    from 0.5 to 2.0 s.  The arm leaves its command; the executor used to re-plan from the
    measurement every ~80 ms and the admittance fed on it (TCP to z = 1.27 m, 6.2 rad/s, no
    event).  Then a safe stop braked it, but its hold was gravity alone, and the push went on
    lifting the TCP to z = 0.91 m (0.33 m after the stop).  Now the stop's torque holds its
    posture (a joint impedance), the executor is done only once the push is over and the arm
    rests there, and the loop, running on to 4 s with the last command, keeps it there: measured
    in MuJoCo, within the joint speed limits throughout."""
    ex, path, speed, times = _own_loop("Wait 4s with \\compliant-behaviour;", np.array([0.0, 0.0, 25.0]),
                                       "instant", "measured", seconds=4.0, after_s=4.0)
    stops = [e for e in ex.events if e["kind"] == "safe_stop"]
    assert stops and ex.done and ex.status == "failed" and "safe stop" in ex.reason, (ex.reason, ex.events)
    assert speed.max() <= 1.0, speed.max()  # measured |q̇| within the limits at every physics step
    assert times[-1] >= 3.99 and speed[-1] * 2.175 < 1e-2  # at rest at the end
    braked = times >= stops[0]["t"] + 0.2  # the stop has braked the motion it found
    drift = np.max(np.linalg.norm(path[braked] - path[braked][0], axis=1))
    assert drift < 0.01, drift  # held while pushed and after (was 0.33 m upwards)
    assert path[:, 2].max() - path[0, 2] < 0.1  # (was 0.43 m)


def test_a_loop_that_faithfully_follows_a_command_from_a_wrong_torque_input_is_stopped_at_the_start():
    """A loop that tracks the command faithfully, but passes tau_applied as zeros: the observer
    then reads the motors' whole torque as an external force, and a compliant Wait with nothing
    pushing followed it 26 cm at 95 % of the joint speed limits, ``running``, no event.  At the
    start the arm rests where the program found it, so the executor now ends such a start in a
    safe stop that names tau_applied; the TCP moves less than 2 mm (measured in MuJoCo)."""
    ex, path, speed, _ = _own_loop("Wait 3s with \\compliant-behaviour;", np.zeros(3), "zeros", "command",
                                   seconds=3.0, after_s=0.5)
    assert ex.done and ex.status == "failed" and "tau_applied" in ex.reason, (ex.status, ex.reason)
    assert [e["kind"] for e in ex.events].count("safe_stop") == 1
    assert np.max(np.linalg.norm(path - path[0], axis=1)) < 2e-3
    assert speed.max() < 0.1


def test_in_a_loop_referenced_to_the_command_the_instantaneous_motor_torque_works_like_the_steps():
    """examples/own_loop.py's loop: the PD tracks the command's segment, so MuJoCo's qfrc_actuator
    after the sub-steps differs little from the period's samples.  Under the same 25 N sideways
    push the compliant Wait yields the same way with either (paths within 5 % of the yield), completes, and
    stays within the joint speed limits; the (S, n) samples are the documented input."""
    runs = {m: _own_loop("Wait 3s with \\compliant-behaviour;", np.array([0.0, 25.0, 0.0]), m, "command")[:3]
            for m in ("instant", "steps")}
    for ex, path, speed in runs.values():
        assert ex.status == "completed" and speed.max() <= 1.0, (ex.reason, speed.max())
        assert np.ptp(path[:, 1]) > 0.1  # it yielded
    k = min(len(runs["instant"][1]), len(runs["steps"][1]))
    apart = np.max(np.linalg.norm(runs["instant"][1][:k] - runs["steps"][1][:k], axis=1))
    assert apart < 0.05 * np.ptp(runs["steps"][1][:, 1])  # 17 mm of a 0.79 m yield
