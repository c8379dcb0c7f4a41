"""The ``dsbp`` console script: one entry point and an explicit list of commands.

Every command is a module of this package with ``add_parser(subparsers)``; its parser sets
``func``, which receives the parsed namespace and returns an exit code. ``COMMANDS`` lists
them in ``dsbp --help`` order. This package is the top of the import chain (``dsbp_env`` <-
``planners`` <- ``agents`` <- ``agents.cli``) and the only code that knows flags and exit
codes. Commands that need an optional extra (torch for ``train``, BenchMARL or RLlib for
``marl``) import it when they run and otherwise say which extra to install.

Errors are mapped to exit codes here, once for every command (``EXIT_CODES``), with one line
on stderr: the library raises domain errors (``ValueError`` subclasses for bad input,
``OSError`` from the file system, Gymnasium's ``DependencyNotInstalled`` for a missing extra)
and never exits itself.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from gymnasium.error import DependencyNotInstalled

from agents.cli import (
    demo,
    evaluate,
    experiments,
    heldout,
    integrators,
    learning_curves,
    marl,
    plan,
    rollout,
    scenarios,
    train,
)
from agents.cli.exits import (  # noqa: F401 (the exit codes are public here)
    EXIT_BAD_INPUT,
    EXIT_CODES,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OS_ERROR,
)
from dsbp_env.errors import one_line

# Every command, in ``dsbp --help`` order (``train`` also adds ``export-npz``).
COMMANDS = (
    demo,
    evaluate,
    heldout,
    plan,
    experiments,
    scenarios,
    integrators,
    train,
    rollout,
    learning_curves,
    marl,
)


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line (and exit 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE (see PROG --help)`` and exit 2."""
        self.exit(
            EXIT_BAD_INPUT, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n"
        )


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every available subcommand."""
    parser = OneLineParser(
        prog="dsbp",
        description="Decoupled sampling-based planning for several cars: env, planners, agents.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


# The commands with subcommands, and the namespace key of their subcommand.
_GROUPS = {
    "scenarios": "scenarios_command",
    "experiments": "study",
    "marl": "marl_command",
    "heldout": "heldout_command",
}


def command_name(args: argparse.Namespace) -> str:
    """``dsbp COMMAND [SUBCOMMAND]`` of the parsed arguments."""
    keys = ("command", *_GROUPS.values())
    parts = [getattr(args, k, None) for k in keys]
    return " ".join(["dsbp", *(p for p in parts if p)])


def name_from_argv(argv: Sequence[str]) -> str:
    """``dsbp COMMAND [SUBCOMMAND]`` read from the raw arguments (before they are parsed)."""
    parts = ["dsbp"]
    for arg in argv[:2]:
        if arg.startswith("-"):
            break
        parts.append(arg)
        if arg not in _GROUPS:
            break
    return " ".join(parts)


def _fail(name: str, message: str, code: int) -> int:
    print(f"{name}: {one_line(message)}", file=sys.stderr)
    return code


def os_error_text(exc: OSError) -> str:
    """``FILE: reason`` of an OSError (its strerror and file names when it has them)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    files = [str(f) for f in (exc.filename, exc.filename2) if f is not None]
    return f"{' -> '.join(files)}: {reason}" if files else reason


def _quiet_stdout() -> None:
    """Point stdout at /dev/null (a closed pipe must not raise again at exit)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _caused_by_interrupt(exc: BaseException) -> bool:
    """True if a KeyboardInterrupt is in the chain of causes of ``exc``: compiled code that
    calls back into Python reports an interrupt there as a SystemError caused by it."""
    seen: set[int] = set()
    cause: BaseException | None = exc
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return True
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return False


def run_command(args: argparse.Namespace) -> int:
    """Call ``args.func(args)`` and map its errors to an exit code and one line on stderr."""
    name = command_name(args)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        return _fail(name, "interrupted", EXIT_INTERRUPTED)
    except SystemError as exc:  # Ctrl-C inside a Python call made by compiled (numba) code
        if not _caused_by_interrupt(exc):
            raise
        return _fail(name, "interrupted", EXIT_INTERRUPTED)
    except (ValueError, FileNotFoundError, DependencyNotInstalled) as exc:
        return _fail(name, f"error: {exc}", EXIT_BAD_INPUT)
    except BrokenPipeError:
        _quiet_stdout()
        return _fail(name, "error: output pipe closed", EXIT_OS_ERROR)
    except OSError as exc:
        return _fail(name, f"error: {os_error_text(exc)}", EXIT_OS_ERROR)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dsbp`` command line; returns the process exit code (``EXIT_CODES``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error (already printed, one line)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    except KeyboardInterrupt:  # while the parser was being built
        return _fail(name_from_argv(argv), "interrupted", EXIT_INTERRUPTED)
    return run_command(args)


def console_main() -> NoReturn:
    """The console script: ``main()``, then exit with its code. After Ctrl-C the process
    ends at once, once its streams are flushed: an interrupt can land in the middle of a
    numba/LLVM compilation, and the half-built compiler objects would otherwise print
    "Exception ignored" tracebacks from their finalizers at interpreter exit."""
    code = main()
    if code == EXIT_INTERRUPTED:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
    sys.exit(code)
