"""Online trajectory generation inside the feedback loop (Algorithm 1, steps 2-3) with Ruckig.

Every cycle a jerk-limited, time-synchronised trajectory is planned from the *measured* task state
(x_k, ẋ_k and the last commanded task acceleration) to the target, and sampled one period ahead:
that is the reference (x_ref(k+1), ẋ_ref(k+1)) the QP tracks.  We use Ruckig's offline
``calculate`` rather than its streaming ``update``: ``update`` continues its previous trajectory when
the input repeats, which would silently decouple the reference from the measured state.

A failed calculation (Ruckig raises ``RuckigError`` on rare numerical corner cases, seen once in
3,300 calls with very large jerk limits) falls back to a braking reference: the velocity is
reduced at the acceleration limit, the position follows it.  ``OtgResult.ok`` reports it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory


@dataclass(frozen=True)
class MotionLimits:
    """Per-DOF limits for the trajectory generator, each shape (dofs,).

    Attributes:
        v_max: velocity [unit/s]; a_max: acceleration [unit/s²]; j_max: jerk [unit/s³].
    """

    v_max: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray


@dataclass(slots=True)
class OtgResult:
    """The reference one period ahead.

    Attributes:
        pos, vel, acc: x_ref(k+1), ẋ_ref(k+1), ẍ_ref(k+1), shape (dofs,).
        duration: time to reach the target along the current plan [s] (NaN on fallback).
        ok: False when Ruckig failed and the braking fallback was used.
    """

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    duration: float
    ok: bool


class TrajectoryGenerator:
    """Re-plans from the measured state every cycle.

    Args:
        dofs: number of planned coordinates.
        period: control period T_s [s].
    """

    def __init__(self, dofs: int, period: float) -> None:
        self.dofs = dofs
        self.period = period
        self._otg = Ruckig(dofs)
        self._inp = InputParameter(dofs)
        self._traj = Trajectory(dofs)
        self._have_plan = False
        self._key: tuple | None = None

    def plan(self, x: np.ndarray, v: np.ndarray, a: np.ndarray, target: np.ndarray, limits: MotionLimits,
             target_vel: np.ndarray | None = None) -> OtgResult:
        """Plan from (x, v, a) to (target, target_vel) and sample at t = T_s.

        Args:
            x, v, a: measured position, velocity and last commanded acceleration, shape (dofs,);
                Ruckig accepts |a| beyond a_max (it brakes back), but the controller keeps it
                just inside.
            target: target position, shape (dofs,); target_vel: its velocity (default: at rest).
                Both are keyed by identity (they change per statement, not per cycle), so pass
                read-only arrays or new ones, never an array modified in place.
            limits: velocity/acceleration/jerk limits.
        """
        inp = self._inp
        key = self._key
        if key is None or key[0] is not limits or key[1] is not target or key[2] is not target_vel:
            self._key = (limits, target, target_vel)  # held, so their ids cannot be reused
            inp.target_position = target.tolist()
            inp.target_velocity = [0.0] * self.dofs if target_vel is None else target_vel.tolist()
            inp.target_acceleration = [0.0] * self.dofs
            inp.max_velocity = limits.v_max.tolist()
            inp.max_acceleration = limits.a_max.tolist()
            inp.max_jerk = limits.j_max.tolist()
        # Ruckig converts Python lists about ten times faster than numpy arrays
        inp.current_position = x.tolist()
        inp.current_velocity = v.tolist()
        inp.current_acceleration = a.tolist()
        try:
            result = self._otg.calculate(inp, self._traj)
        except RuckigError:
            result = Result.Error
        if result in (Result.Working, Result.Finished):
            p, vv, aa = self._traj.at_time(self.period)
            self._have_plan = True
            return OtgResult(np.array(p), np.array(vv), np.array(aa), self._traj.duration, True)
        self._have_plan = False
        return self._brake(x, v, limits)

    def sample_last_plan(self, samples: int = 50) -> np.ndarray | None:
        """Positions along the most recent plan, shape (samples, dofs), or None (for Fig. 10)."""
        if not self._have_plan:
            return None
        ts = np.linspace(0.0, self._traj.duration, samples)
        return np.array([self._traj.at_time(t)[0] for t in ts])

    def _brake(self, x: np.ndarray, v: np.ndarray, limits: MotionLimits) -> OtgResult:
        T = self.period
        acc = np.clip(-v / T, -limits.a_max, limits.a_max)
        return OtgResult(x + T * v + 0.5 * T * T * acc, v + T * acc, acc, float("nan"), False)
