"""What the gripper statements share (``Open``, ``Close``, ``Grasp``, ``Release``): the compile-time
check that the robot has fingers to move, the statement's own finger speed, and the runner that
moves the fingers with the arm held where it is.

The fingers' command is the run's ``Hand`` (``runtime/hand.py``): a statement sets it, and every
later statement's ``Drive`` carries it on, so the fingers stay as the last gripper statement left
them.
"""

from __future__ import annotations

from reactive_lang.lang import ast
from reactive_lang.lang.compiler import Compiler, Head
from reactive_lang.runtime.hand import Settle
from reactive_lang.runtime.runners import Outcome, Runner, StatementStatus, Tick

#: The fingers reach an opening when they are this close to it [m].
WIDTH_TOLERANCE_M = 2e-3


def check_gripper(c: Compiler, kind: str, span: ast.Span) -> bool:
    """The robot has fingers the plant moves; else an error at ``span`` (returns False)."""
    g = c.robot.gripper
    if g is not None and g.actuated:
        return True
    why = ("has no gripper (its profile has no [gripper] table)" if g is None else
           "has a gripper its plant holds fixed ([gripper] held = true)")
    c.error(f"{kind} needs a gripper, and the robot '{c.robot.name}' {why}", span,
            "use a robot whose profile names its finger joints in [gripper] (rlang robots: the gripper "
            "column; docs/robots.md), or drop the gripper statement")
    return False


def check_width(c: Compiler, head: Head, kind: str) -> bool:
    """``\\width`` within the gripper's range; else an error at the modifier (returns False)."""
    width, g = head.settings.grip_width, c.robot.gripper
    if width is None or sum(g.lower) <= width <= g.max_width:
        return True
    span = next((m.span for m in head.modifiers if getattr(m, "key", None) == "grip_width"), head.span)
    c.error(f"{kind} \\width={100 * width:g}cm is outside the gripper's range "
            f"[{100 * sum(g.lower):g}, {100 * g.max_width:g}] cm", span)
    return False


def check_force(c: Compiler, head: Head, kind: str) -> bool:
    """``\\force`` within the gripper's force; else an error at the modifier (returns False)."""
    force, g = head.settings.grip_force, c.robot.gripper
    if force is None or force <= g.force_max:
        return True
    span = next((m.span for m in head.modifiers if getattr(m, "key", None) == "grip_force"), head.span)
    c.error(f"{kind} \\force={force:g}N is more than the gripper's {g.force_max:g} N per finger", span)
    return False


def own_speed(head: Head, span: ast.Span) -> float | None:
    """The statement's own ``\\speed`` [m/s] (the fingers' on ``Open`` and ``Close``), not an
    ``always`` one (that bounds the TCP): the last ``speed`` value written within ``span``."""
    inside = [m.value for m in head.modifiers if getattr(m, "key", None) == "speed" and m.span is not None
              and (span.line, span.column) <= (m.span.line, m.span.column)
              and (m.span.end_line, m.span.end_column) <= (span.end_line, span.end_column)]
    return inside[-1] if inside else None


class FingerRunner(Runner):
    """Moves the fingers to ``st.width_m`` with ``st.force_n`` at ``st.finger_speed`` while the
    arm holds its pose; completes once the fingers have settled, at the opening or stopped by what
    is between them (``Close``), fails if ``st.must_reach`` and they stopped short of it (``Open``
    against something), times out after ``st.timeout_s``."""

    def __init__(self, st, plan, env, t0, tcp_vel, final=False, zone=None):
        super().__init__(st, plan, env, t0, tcp_vel, final, zone)
        self._settle = Settle(env.period)
        if env.hand is not None:
            env.hand.move(st.width_m(env.hand.spec), st.force_n, st.finger_speed)

    def done(self, tick: Tick) -> Outcome | None:
        hand = self.env.hand
        if hand is None:
            return Outcome(StatementStatus.FAILED, f"{self.st.kind}: this run has no gripper")
        if self._settle(tick.gripper):
            goal, width = hand.command.width, tick.gripper.width
            if self.st.must_reach and abs(width - goal) > WIDTH_TOLERANCE_M:
                return Outcome(StatementStatus.FAILED, f"the fingers stopped at {1e3 * width:.1f} mm, short of "
                                                       f"{1e3 * goal:.1f} mm")
            return Outcome(StatementStatus.COMPLETED)
        if tick.t >= self.t0 + self.st.timeout_s - 1e-9:
            return Outcome(StatementStatus.TIMEOUT, f"the fingers did not settle within {self.st.timeout_s:g} s")
        return None
