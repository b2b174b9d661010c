"""Locations of the package's data files, valid from a checkout and from an installed wheel."""

from __future__ import annotations

from pathlib import Path

_PKG = Path(__file__).resolve().parent

ASSETS = _PKG / "sim" / "assets"
ARM_XML = ASSETS / "arm.xml"
SCENE_XML = ASSETS / "scene.xml"


def grammar_path() -> Path:
    """Path of ``rlang.lark``: packaged copy in a wheel, ``grammar/`` in a checkout."""
    packaged = _PKG / "grammar" / "rlang.lark"
    if packaged.is_file():
        return packaged
    return _PKG.parent / "grammar" / "rlang.lark"
