"""The ``rlang`` command line.  Exit codes: 0 completed, 1 run failed, 2 usage/parse/semantic error."""

from __future__ import annotations

import argparse
import sys

from reactive_lang import __version__


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="rlang",
        description="reactive_lang: declarative robot programs executed by a robust reactive controller.",
    )
    ap.add_argument("--version", action="version", version=f"rlang {__version__}")
    ap.add_subparsers(dest="command", metavar="COMMAND")
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.command is None:
        ap.print_help()
        return 2
    return 2  # pragma: no cover - every subcommand returns before this


if __name__ == "__main__":
    sys.exit(main())
