"""MuJoCo, imported with offscreen rendering as its default.

mujoco chooses its OpenGL backend once, when it is first imported, from ``MUJOCO_GL``.  rlang
renders offscreen (the eye camera, the video, the browser view's eye image), so where that
variable is unset this module sets it to ``egl`` (Mesa's or a GPU driver's, no display needed)
just before the import; a value the user set is kept.  Every module of the package imports MuJoCo
from here (``from reactive_lang.mjgl import mujoco``, ``tests/test_imports.py`` checks it), so
``import reactive_lang`` and the language layer leave the environment alone, and the variable is
set only in a process that loads the simulator.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402  (after the default above)

__all__ = ["mujoco"]
