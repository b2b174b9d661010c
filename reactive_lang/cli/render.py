"""Terminal rendering (rich): run progress and the summary table."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table


def _fmt(x, unit: str = "", digits: int = 1) -> str:
    if x is None:
        return "—"
    return f"{x:.{digits}f}{unit}"


def summary_table(summary: dict) -> Table:
    """One table: outcome, statements, margins, timing, events."""
    ok = summary["status"] == "completed"
    t = Table(title=f"[bold {'green' if ok else 'red'}]{summary['status']}[/]"
                    + (f" — {summary['reason']}" if summary["reason"] else ""), show_header=False,
              title_justify="left")
    t.add_column("what", style="cyan")
    t.add_column("value")
    t.add_row("simulated time", f"{summary['sim_time_s']:.2f} s ({summary['cycles']} cycles)")
    for s in summary["statements"]:
        t.add_row(f"line {s['line']} {s['kind']}", f"{s['status']} in {_fmt(s['duration_s'], ' s', 2)}"
                  + (f" — {s['reason']}" if s["reason"] else "") + (f" [{s['call']}]" if s.get("call") else ""))
    wall = summary["min_wall_margin_m"]
    t.add_row("min wall margin", "—" if wall is None else f"{1e3 * wall:.1f} mm")
    t.add_row("min image margin", _fmt(summary["min_image_margin_px"], " px"))
    jv = summary["max_joint_limit_violation"]  # None in a summary read back from JSON (NaN)
    t.add_row("joint limit violation", "—" if jv is None else f"{jv:.2e} rad")
    t.add_row("max torque / limit", _fmt(summary["max_torque_ratio"], "", 2))
    c, q = summary["cycle_time_us"], summary["qp_time_us"]
    t.add_row("cycle time", f"median {_fmt(c['median'], ' µs', 0)}, p99 {_fmt(c['p99'], ' µs', 0)}")
    t.add_row("QP (stage 1)", f"median {_fmt(q['median'], ' µs', 0)}, p99 {_fmt(q['p99'], ' µs', 0)}, "
                              f"{summary['qp_size']['variables']}×{summary['qp_size']['constraints']}")
    events = [e for e in summary["events"] if e["kind"] != "statement"]
    if events:
        shown = events[:8]
        t.add_row("events", "\n".join(f"{e['t']:.2f} s {e['kind']}: {e['detail']}" for e in shown)
                  + (f"\n… {len(events) - len(shown)} more" if len(events) > len(shown) else ""))
    return t


def console(stderr: bool = False) -> Console:
    return Console(stderr=stderr, highlight=False)
