"""reactive_lang: a declarative robot-programming language and its robust reactive controller.

The method is Zanchettin & Rocco, "Motion planning for robotic manipulators using robust
constrained control", Control Engineering Practice 59 (2017).

The package is a library first; ``rlang`` is one client of it:

```python
import reactive_lang as rl

prog = rl.compile("MoveTo pose(0.45, 0.10, 0.35) with \\\\z-wall>=0.2;")
res = rl.run(prog, camera=False)
print(res.status, res.log["tcp_pos"][-1])
```

The names in ``__all__`` are the public API; every other module and name is private and may change.
"""

import os as _os
from typing import TYPE_CHECKING
import sys as _sys

if _sys.argv and _os.path.basename(_sys.argv[0]) == "rlang":  # the console script: a signal during
    from reactive_lang.cli import early as _early  # the imports below ends it cleanly (cli/early.py)

    _early.install()

__version__ = "0.1.0"

# The public names, imported when first used (PEP 562): ``import reactive_lang`` loads neither the
# simulator nor the kernels, so that the language layer (``rlang check``, ``rlang fmt``, the language
# server) starts light.  Static tools (type checkers, the API reference) read the imports below.
_LAZY = {
    **dict.fromkeys(("ARM_MJCF", "DEFAULT_ROBOT", "CameraFeatures", "Executor", "ExecutorCommand", "Program",
                     "RunResult", "compile", "compile_file", "load_scenario", "parse_scenario", "robots", "run",
                     "sweep", "sweep_totals"), "reactive_lang.api"),
    **dict.fromkeys(("Diagnostic", "ProgramError", "ReactiveLangError", "RobotError", "ScenarioError"),
                    "reactive_lang.errors"),
    "Scenario": "reactive_lang.sim.scenario",
}

if TYPE_CHECKING:
    from reactive_lang.api import (
        ARM_MJCF,
        DEFAULT_ROBOT,
        CameraFeatures,
        Executor,
        ExecutorCommand,
        Program,
        RunResult,
        compile,
        compile_file,
        load_scenario,
        parse_scenario,
        robots,
        run,
        sweep,
        sweep_totals,
    )
    from reactive_lang.errors import Diagnostic, ProgramError, ReactiveLangError, RobotError, ScenarioError
    from reactive_lang.sim.scenario import Scenario


def __getattr__(name: str):
    """A public name, imported from its module on first use (then cached in this module)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "compile", "compile_file", "run", "sweep", "sweep_totals", "load_scenario", "parse_scenario", "robots",
    "Program", "RunResult", "Scenario", "DEFAULT_ROBOT", "ARM_MJCF", "Executor", "ExecutorCommand", "CameraFeatures",
    "ReactiveLangError", "ProgramError", "ScenarioError", "RobotError", "Diagnostic",
    "__version__",
]
