"""Drive your own MuJoCo model of the default arm with the reactive controller (rl.Executor).

The simulation here is yours: a plain ``mujoco.MjModel`` loaded from the default arm's MJCF, stepped
at 1 ms in your loop, with your own joint PD around the controller's command.  rlang only sees the
measured joint state, and the motors' torque at each physics step of the period (the momentum
observer's input), every 4 ms and answers with the next command.

The program asks for a target 5 cm behind a virtual wall: the controller stops the TCP on the
wall, and the executor ends saying the move was blocked.  The script checks that with MuJoCo's own
kinematics (the ``tcp`` site), not with anything the controller believes.

Run: ``python examples/own_loop.py``
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

import reactive_lang as rl

WALL_X = 0.50  # [m]
# a constant target behind its own wall would be refused before motion: `here + (...)` is known at run time
PROGRAM = f"MoveTo pose(0.45, 0.0, 0.35);\nMoveTo here + (0.10, 0, 0) with \\x-wall<={WALL_X} \\timeout=15s;"
HOME = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])  # [rad]
DT, SUBSTEPS = 0.004, 4  # the controller's period and the physics steps in it (1 ms)


def main() -> dict:
    model = mujoco.MjModel.from_xml_path(str(rl.ARM_MJCF))
    model.opt.timestep = DT / SUBSTEPS
    data = mujoco.MjData(model)
    # the arm's 7 joints come first; the gripper's two finger joints and their position servos
    # follow (arm.xml): the fingers are held at the start opening, where the controller's model has them
    arm = slice(0, 7)
    data.qpos[arm] = HOME
    data.qpos[7:9] = data.ctrl[7:9] = 0.022
    mujoco.mj_forward(model, data)
    tcp = model.site("tcp").id
    limit = model.actuator_ctrlrange[arm, 1]

    # our own axis controller: a joint PD (10 Hz, critically damped) on the diagonal inertia
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    w = 2 * math.pi * 10.0
    kp, kd = np.diag(mass)[arm] * w * w, np.diag(mass)[arm] * 2 * w

    ex = rl.Executor(rl.compile(PROGRAM), dt=DT)
    tcp_x = []
    motors = np.zeros((SUBSTEPS, 7))  # the motors' torque at each physics step of the period
    while not ex.done:
        cmd = ex.step(data.qpos[arm].copy(), data.qvel[arm].copy(), t=data.time, tau_applied=motors)
        for k in range(SUBSTEPS):
            # the reference: the command's constant-acceleration segment (cmd.u) that ends at
            # (q_next, qd_next), `rem` before its end; referenced to the command, not to the
            # measured state, so that the PD holds the arm on it against a push
            rem = DT - (k + 1) * DT / SUBSTEPS
            q_ref = cmd.q_next - cmd.qd_next * rem + 0.5 * cmd.u * rem * rem
            qd_ref = cmd.qd_next - cmd.u * rem
            data.ctrl[arm] = np.clip(cmd.tau + kp * (q_ref - data.qpos[arm]) + kd * (qd_ref - data.qvel[arm]),
                                     -limit, limit)
            mujoco.mj_step(model, data)
            motors[k] = data.qfrc_actuator[arm]
            tcp_x.append(float(data.site_xpos[tcp][0]))
    tcp_x = np.array(tcp_x)
    result = {"status": ex.status, "reason": ex.reason, "statement": ex.statements[-1]["status"],
              "max_tcp_x": float(tcp_x.max()),
              "final_tcp_x": float(tcp_x[-1]), "sim_time_s": float(data.time)}
    return result


if __name__ == "__main__":
    r = main()
    print(f"executor: {r['status']}, the move {r['statement']} ({r['reason']})")
    print(f"TCP x (MuJoCo): max {r['max_tcp_x']:.4f} m, final {r['final_tcp_x']:.4f} m; wall at x <= {WALL_X} m")
    assert r["max_tcp_x"] <= WALL_X + 1e-3, "the wall was crossed"
    assert abs(r["final_tcp_x"] - WALL_X) <= 3e-3, "the arm does not rest on the wall"
    assert r["status"] == "failed" and r["statement"] == "blocked", "the executor did not end blocked"
