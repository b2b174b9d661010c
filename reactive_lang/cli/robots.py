"""``rlang robots``: the built-in robots (and any profiles given) with their joints, reach, limits,
camera and gripper, as a rich table or ``--json``.

Wiring in ``cli/main.py``: ``add_robots_parser(sub)`` in ``build_parser`` and ``"robots": cmd_robots``
in ``main``'s handler table.
"""

from __future__ import annotations

import argparse
import sys

from reactive_lang.robot.profile import builtin_names, load_robot
from reactive_lang.robot.spec import RobotError, RobotSpec

EXIT_OK, EXIT_USAGE = 0, 2


def add_robots_parser(sub) -> argparse.ArgumentParser:
    """Register ``robots`` on ``build_parser``'s subparsers; returns the subparser."""
    parser = sub.add_parser("robots", help="the built-in robots: joints, reach, limits, camera, gripper")
    _arguments(parser)
    return parser


def robots_parser() -> argparse.ArgumentParser:
    """A standalone parser for ``robots``' arguments (tests, ``python -m``)."""
    parser = argparse.ArgumentParser(prog="rlang robots")
    _arguments(parser)
    return parser


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("profiles", nargs="*", metavar="PROFILE.toml",
                        help="also describe these profiles (default: only the built-in robots)")
    parser.add_argument("--json", action="store_true", help="print a JSON list, one object per robot")


def describe(spec: RobotSpec) -> dict:
    """One robot as a JSON-able dict (units: m, rad, rad/s, rad/s², N·m)."""
    lim = spec.limits
    check = spec.model_check
    return {
        "name": spec.name,
        "model": str(spec.model_path),
        "joints": spec.nq,
        "joint_names": list(spec.joint_names),
        "reach_m": round(float(spec.reach_m), 4),
        "shoulder": [round(float(x), 4) for x in spec.shoulder],
        "q_min": [round(float(x), 4) for x in lim.q_min],
        "q_max": [round(float(x), 4) for x in lim.q_max],
        "qd_max": [round(float(x), 4) for x in lim.qd_max],
        "qdd_max": [round(float(x), 4) for x in lim.qdd_max],
        "tau_max": [round(float(x), 4) for x in lim.tau_max],
        "home": [round(float(x), 4) for x in spec.home],
        "camera": None if spec.camera is None else {"name": spec.camera.name, "width": spec.camera.width,
                                                    "height": spec.camera.height, "fovy_deg": spec.camera.fovy_deg},
        "gripper": None if spec.gripper is None else {"joints": list(spec.gripper.joints),
                                                      "range": [spec.gripper.lower[0], spec.gripper.upper[0]],
                                                      "actuated": spec.gripper.actuated,
                                                      "force_max": spec.gripper.force_max},
        "redundant": spec.nq > 6,
        "engine_check": None if check is None else {"mass": check.mass, "bias": check.bias, "pos_m": check.pos_m,
                                                    "seconds": round(check.seconds, 4)},
    }


def cmd_robots(args) -> int:
    """Print the robots; exit 0, or 2 when a profile cannot be loaded (a located message)."""
    from reactive_lang.cli.render import console

    specs = []
    try:
        for name in list(builtin_names()) + list(getattr(args, "profiles", []) or []):
            specs.append(load_robot(name))
    except RobotError as exc:
        print(f"rlang robots: error: {exc}", file=sys.stderr)  # plain: one unwrapped, greppable line
        return EXIT_USAGE
    rows = [describe(s) for s in specs]
    if args.json:
        import json

        print(json.dumps(rows, indent=2))
        return EXIT_OK
    from rich.table import Table

    table = Table(title="robots (--robot NAME or --robot PROFILE.toml)")
    for col, just in (("name", "left"), ("joints", "right"), ("reach", "right"), ("q̇ max rad/s", "right"),
                      ("τ max N·m", "right"), ("camera", "left"), ("gripper", "left")):
        table.add_column(col, justify=just)
    for spec in specs:
        lim = spec.limits
        table.add_row(
            spec.name,
            f"{spec.nq}" + ("" if spec.nq > 6 else "*"),
            f"{spec.reach_m:.2f} m",
            f"{lim.qd_max.min():.2f}–{lim.qd_max.max():.2f}",
            f"{lim.tau_max.min():.0f}–{lim.tau_max.max():.0f}",
            "—" if spec.camera is None else f"{spec.camera.width}×{spec.camera.height}",
            "—" if spec.gripper is None else
            f"{len(spec.gripper.joints)} fingers, {'actuated' if spec.gripper.actuated else 'held'}",
        )
    table.caption = "* no null space: stage 2 (redundancy) is skipped; reach is an upper bound from the shoulder"
    out = console()
    out.print(table)
    for spec in specs:  # the joints by name, with their ranges
        lim = spec.limits
        out.print(f"[bold]{spec.name}[/] joints (rad): " + ", ".join(
            f"{n} [{lo:+.2f}, {hi:+.2f}]" for n, lo, hi in zip(spec.joint_names, lim.q_min, lim.q_max)))
    return EXIT_OK
