"""``rl.Executor``: the reactive controller stepped by a loop you own (the Python API's embedding).

It lives apart from ``api.py`` so that compiling a program (``rl.compile``, ``rlang check``, the
language server) loads no controller; ``reactive_lang.api`` hands it out on first use.
"""

from __future__ import annotations

import os

from reactive_lang.api import _NUMBER, Program, ScenarioLike, _check_type, _robot, _scenario
from reactive_lang.errors import RobotError
from reactive_lang.runtime.executor import CameraFeatures, ExecutorCommand
from reactive_lang.runtime.executor import Executor as _Executor

__all__ = ["CameraFeatures", "Executor", "ExecutorCommand"]


class Executor(_Executor):
    """The reactive controller alone, stepped by a loop you own (your MuJoCo model, another
    simulator, a real robot's interface): the same statement runners, stall and violation logic
    and constraint set as `run`, without a simulator inside.

    ```python
    ex = rl.Executor(prog, dt=0.004)
    while not ex.done:
        cmd = ex.step(q, qd)                  # the measured joint state
        q, qd = my_plant(cmd.q_next, cmd.qd_next, cmd.tau)
    print(ex.status, ex.reason)
    ```

    Args:
        prog: from `compile`.
        robot: None (the program's robot), or that robot's name or profile; another raises `RobotError`.
        dt: the control period [s], 0.001 to 0.05; call `step` once per period.
        axis_mode: ``"position"``: your axis controllers track ``cmd.q_next``/``cmd.qd_next`` (with
            ``cmd.tau`` as feed-forward); ``"torque"``: you apply ``cmd.tau``.
        object_radius: the object's radius for ``\\visibility`` [m].
        nominal: every uncertainty bound zero (as `run`'s ``nominal``).
        variant: the robust set, ``"tightened"`` or ``"paper"``.
        time_budget_s: the program ends after this long [s] from the first `step`, the running
            statement braked to rest (``timeout``; a runaway ``while`` ends so); None: no limit.
        scenario: the world your loop runs in, as `run`'s: its ``[[obstacle]]`` entries and the
            table get the obstacle rows (every link keeps its clearance); None: no world known,
            no obstacle rows.

    Raises:
        RobotError: an unknown robot, or one the program was not compiled for.
        ValueError: ``dt``, ``axis_mode``, ``variant`` or ``time_budget_s`` out of range.
        TypeError: an argument of the wrong type (a flag is a bool: ``camera="no"`` is refused).
    """

    def __init__(self, prog: Program, robot: str | os.PathLike[str] | None = None, dt: float = 0.004, *,
                 axis_mode: str = "position", object_radius: float = 0.03, nominal: bool = False,
                 variant: str = "tightened", time_budget_s: float | None = None,
                 scenario: ScenarioLike = None) -> None:
        if not isinstance(prog, Program):
            raise TypeError(f"Executor() takes a Program from rl.compile(), not {type(prog).__name__}")
        _check_type("dt", dt, _NUMBER, "a number [s]")
        _check_type("axis_mode", axis_mode, (str,), "a str")
        _check_type("object_radius", object_radius, _NUMBER, "a number [m]")
        _check_type("nominal", nominal, (bool,), "a bool")
        _check_type("variant", variant, (str,), "a str")
        _check_type("time_budget_s", time_budget_s, _NUMBER, "a number [s]", optional=True)
        spec = prog.spec if robot is None else _robot(robot)
        if spec.name != prog.robot:
            raise RobotError(f"the program was compiled for {prog.robot!r}, not {spec.name!r}: compile it with "
                             f"robot={spec.name!r}")
        world = {}
        if scenario is not None:
            from reactive_lang.sim.scenario import table_height

            world = dict(obstacles=_scenario(scenario).obstacles, table_z=table_height())
        super().__init__(prog.statements, spec, dt, prog.source, axis_mode, object_radius, nominal=nominal,
                         variant=variant, time_budget_s=time_budget_s, **world)
