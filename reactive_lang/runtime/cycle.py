"""One control cycle from sensed inputs to a command, shared by the simulator's session and the
embedded executor: the admittance filter's step (eqs. 13-14), the controller's step (Algorithm 1)
and the admittance's reconciliation with what the QP allowed.
"""

from __future__ import annotations

import numpy as np

from reactive_lang.control.admittance import Admittance
from reactive_lang.control.constraints import RunState
from reactive_lang.control.controller import Command, Controller, Measurement
from reactive_lang.control.plan import Plan
from reactive_lang.runtime.sensing import Sensed


class ControlCycle:
    """Holds what passes from one cycle to the next: the task acceleration of the last command,
    which the next cycle's generator starts from, unless the plan changed between Cartesian and
    joint space (a recovery, or back from it: then it starts from rest in its own space).

    Args:
        controller: the reactive controller.
        nq: the robot's joint count.
    """

    def __init__(self, controller: Controller, nq: int):
        self.controller, self.nq = controller, nq
        self.task_acc: np.ndarray | None = None
        self._cartesian: bool | None = None  # the kind of the last cycle's plan

    def restart(self, plan: Plan) -> None:
        """The next cycle starts a plan from rest in its task space (a new statement)."""
        self.task_acc = np.zeros(6 if plan.is_cartesian else self.nq)
        self._cartesian = plan.is_cartesian

    def step(self, sensed: Sensed, plan: Plan, adm: Admittance | None, run: RunState | None = None) -> Command:
        """The command for this cycle (``run``: the statement's latches, ``Runner.run_state``)."""
        admittance = None
        if adm is not None:
            snap = sensed.snapshot
            vel = snap.jac[snap.index(plan.frame), :3] @ snap.qd if plan.is_cartesian else None
            dx, dv_next = adm.step(sensed.force, vel)
            plan_vel = adm.plan_vel.copy()
            admittance = (plan_vel, dx, dv_next)
        n_task = 6 if plan.is_cartesian else self.nq
        acc = self.task_acc
        if acc is None or plan.is_cartesian != self._cartesian:  # (a recovery, or back from it: from rest)
            acc = np.zeros(n_task)
        self._cartesian = plan.is_cartesian
        cmd = self.controller.step(Measurement(sensed.snapshot, acc, admittance, sensed.object_features, sensed.tracking,
                                               sensed.tau_ext, sensed.joint_tracking), plan, run)
        if adm is not None and plan.is_cartesian:
            adm.reconcile(cmd.plan_vel[:3], cmd.task_vel_next[:3])
        self.task_acc = cmd.task_acc
        return cmd
