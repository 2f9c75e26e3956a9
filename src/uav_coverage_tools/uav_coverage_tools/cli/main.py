"""``uav-coverage``: the command line of the UAV coverage swarm.

Subcommands live in small modules listed in ``COMMANDS`` (name -> module). Each module defines
``HELP`` (one line), ``DESCRIPTION`` (the ``--help`` text, with an example),
``add_arguments(parser)`` and ``handle(args) -> int`` (the exit status). Heavy imports belong
inside ``handle`` so ``--help`` stays fast. A handler raises ``CliError`` for bad input:
one line on stderr, exit status 2. Adding a subcommand is one line here plus its module.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import Optional, Sequence

from .errors import CliError

PROG = "uav-coverage"

# subcommand name -> module (in the order --help lists them)
COMMANDS: dict[str, str] = {
    "run": "uav_coverage_tools.cli.cmd_run",
    "collect": "uav_coverage_tools.cli.cmd_collect",
    "train": "uav_coverage_tools.cli.cmd_train",
    "export": "uav_coverage_tools.cli.cmd_export",
    "bench": "uav_coverage_tools.cli.cmd_bench",
}

DESCRIPTION = """\
Plan and fly a UAV swarm over a grid coverage mission: headless or on ROS 2, with the greedy,
random, teacher or student policies.

examples:
  uav-coverage run --scenario scenarios/example.yaml --policy greedy --out runs/example
  uav-coverage run --help
"""


def build_parser() -> argparse.ArgumentParser:
    """The full parser: one subparser per entry of ``COMMANDS``."""
    parser = argparse.ArgumentParser(prog=PROG, description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    subs = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        sub = subs.add_parser(name, help=module.HELP, description=module.DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(sub)
        sub.set_defaults(_handle=module.handle)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Parse ``argv`` (default: ``sys.argv[1:]``), run the subcommand, return its exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_handle", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args._handle(args) or 0)
    except CliError as e:
        print(f"{PROG} {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG} {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
