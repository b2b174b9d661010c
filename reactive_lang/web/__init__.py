"""``rlang view``: the run in the browser (a 3-D page served by viser), replayed or live.

The page needs the ``view`` extra (``pip install -e ".[view]"``); ``require_viewer`` says so.
"""

from __future__ import annotations

#: Where the page binds unless told otherwise: this machine only.
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080

#: What ``rlang view`` prints when the extra is missing.
INSTALL_HINT = 'the browser view needs the "view" extra: pip install -e ".[view]"  (or: pip install viser)'


def require_viewer() -> str | None:
    """None when the page can be served here, else why not and how to install it."""
    try:
        import trimesh  # noqa: F401
        import viser  # noqa: F401
    except ImportError as exc:
        return f"{INSTALL_HINT} ({exc})"
    return None
