"""``slosh-ocp <command>``: thin argument parsing over the library."""
from __future__ import annotations

import argparse
import json
import sys

from .config import ConfigError, load_config
from .meniscus import YoungLaplaceError
from .modes import format_modes_table, modes_report
from .tank import TankModelError

EXIT_USAGE = 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="slosh-ocp",
        description="Low-gravity multi-tank propellant slosh coupled to spacecraft dynamics.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    modes = sub.add_parser("modes", help="tank-fixed natural frequencies and slosh masses")
    modes.add_argument("config", help="spacecraft TOML file")
    modes.add_argument("--json", action="store_true", help="print a JSON document instead of a table")
    return parser


def _run_modes(args: argparse.Namespace) -> int:
    cfg = load_config(args.config)
    report = modes_report(cfg)
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(format_modes_table(report))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input)."""
    args = _parser().parse_args(argv)
    try:
        return {"modes": _run_modes}[args.command](args)
    except (ConfigError, TankModelError, YoungLaplaceError) as exc:
        print(f"slosh-ocp: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
