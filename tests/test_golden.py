"""Golden programs: each example's AST and run outcome (fixed seed) against reviewed files.

``pytest --update-goldens`` rewrites them; review the diff before committing it.
"""

import json
import re
from pathlib import Path

import pytest

from reactive_lang.lang.ast import to_json
from reactive_lang.lang.parser import parse
from conftest import shared_run
from reactive_lang.runtime.session import Session

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = sorted((ROOT / "programs").glob("*.rl"))
GOLDEN = Path(__file__).parent / "golden" / "programs"


def scenario_of(path: Path):
    """The scenario file a program names in its ``# scenario:`` comment, or None."""
    m = re.search(r"^# scenario: (\S+)", path.read_text(), re.M)
    return path.parent / m.group(1) if m else None


def outcome(session: Session, result) -> dict:
    """The reviewed part of a run: outcomes, rounded margins and final pose — no timings."""
    s = session.summary(result)

    def r(x, k):
        return None if x is None else round(x, k)

    return {
        "status": s["status"],
        "reason": re.sub(r"\d+\.\d+", "#", s["reason"]),
        "statements": [[st["kind"], st["status"]] for st in s["statements"]],
        "min_wall_margin_mm": r(None if s["min_wall_margin_m"] is None else 1e3 * s["min_wall_margin_m"], 0),
        "min_image_margin_px": r(s["min_image_margin_px"], -1),
        "max_joint_limit_violation": r(s["max_joint_limit_violation"], 4),
        "final_tcp_pos_cm": [round(100 * x) for x in s["final_tcp_pos"]],
    }


def check(path: Path, data, update: bool) -> None:
    text = json.dumps(data, indent=1, sort_keys=True) + "\n"
    if update:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    assert path.exists(), f"no golden {path.name}: run pytest --update-goldens and review it"
    assert json.loads(path.read_text()) == json.loads(text)


def test_at_least_eight_programs_cover_every_construct():
    assert len(PROGRAMS) >= 8
    text = "\n".join(p.read_text() for p in PROGRAMS)
    for construct in ["MoveTo", "MoveJ", "Wait", "Stop", "let ", "always", "above", "pose(", "+ (",
                      "\\compliant-behaviour", "\\visibility", "\\x-wall", "\\y-wall", "\\z-wall",
                      "\\speed", "\\accel", "\\timeout", "\\until", "\\nominal"]:
        assert construct in text, construct


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.stem)
def test_ast_golden(path, update_goldens):
    check(GOLDEN / f"{path.stem}.ast.json", to_json(parse(path.read_text(), path.name)), update_goldens)


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.stem)
def test_run_golden(path, update_goldens):
    """Each program's run with default options (shared: tests/test_paper.py reads paper_grasp's)."""
    session, result = shared_run(path.read_text(), path.name, scenario_of(path))
    check(GOLDEN / f"{path.stem}.summary.json", outcome(session, result), update_goldens)
