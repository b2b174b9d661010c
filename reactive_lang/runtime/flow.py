"""How a statement ends the blocks around it, apart from the interpreter (``runtime/program.py``)
so that the block statements' modules, which the language layer loads, need none of the run-time
machinery."""

from __future__ import annotations

from enum import Enum


class Flow(Enum):
    """How a statement ends the blocks around it: ``break`` the innermost loop, ``return`` the
    procedure, ``Stop`` (END) or a statement that did not complete (FAIL) the program."""

    BREAK = "break"
    RETURN = "return"
    END = "end"
    FAIL = "fail"
