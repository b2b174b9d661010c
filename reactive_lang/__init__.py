"""reactive_lang: a declarative robot-programming language and its robust reactive controller.

The method is Zanchettin & Rocco, "Motion planning for robotic manipulators using robust
constrained control", Control Engineering Practice 59 (2017).
"""

import os as _os

# Offscreen rendering through EGL (Mesa or a GPU driver) unless the user chose otherwise; it must be
# set before mujoco creates a GL context.
_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
