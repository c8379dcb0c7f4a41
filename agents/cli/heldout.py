"""``dsbp heldout ...``: the frozen held-out procedural map sets (``agents.evaluation.heldout``).

- ``dsbp heldout list``: each set, its file and its number of scenarios
- ``dsbp heldout write [NAME ...]``: draw sets from the CURRENT generator (only to create a
  new set: an existing file is refused)
"""

from __future__ import annotations

import argparse

from agents.evaluation.heldout import HELDOUT_SETS, heldout_path, load_heldout, write_heldout


def _run_list(args: argparse.Namespace) -> int:
    for name in HELDOUT_SETS:
        print(name, heldout_path(name), len(load_heldout(name)), "scenarios")
    return 0


def _run_write(args: argparse.Namespace) -> int:
    try:
        paths = write_heldout(args.names or tuple(HELDOUT_SETS))
    except FileExistsError as exc:  # a refusal, not an OS failure: bad input (exit 2)
        raise ValueError(str(exc)) from exc
    for path in paths:
        print("wrote", path)
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``dsbp heldout {list,write}``."""
    parser = sub.add_parser(
        "heldout",
        help="the frozen held-out procedural map sets (list, write a new one)",
        description="The frozen held-out procedural map sets (100 maps each with 2, 4 or 8 cars "
        "and 10 obstacles, package data): list them, or write a new set from the current "
        "generator.",
    )
    cmds = parser.add_subparsers(dest="heldout_command", metavar="ACTION")
    cmds.required = True
    p = cmds.add_parser("list", help="each set, its file and its number of scenarios")
    p.set_defaults(func=_run_list)
    p = cmds.add_parser(
        "write",
        help="draw sets from the current generator (refuses to overwrite a frozen set)",
    )
    p.add_argument(
        "names",
        nargs="*",
        metavar="NAME",
        help=f"the sets to write (default all: {', '.join(HELDOUT_SETS)})",
    )
    p.set_defaults(func=_run_write)
