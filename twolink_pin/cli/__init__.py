"""The ``twolink-ilc`` command line.

Each sub-command lives in its own module of this package, which exposes
``add_parser(subparsers)`` and a ``run(args) -> int`` handler set with ``set_defaults(func=...)``;
what they share (option parsers and checks, the experiment options, output-path checks, the
one-line reports on stderr) is in :mod:`twolink_pin.cli._common`.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from collections.abc import Sequence

from twolink_pin.cli._common import report

#: sub-command modules, in the order ``--help`` lists them
_COMMANDS = ("paper", "run", "sweep", "session", "robustness")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``twolink-ilc`` with every sub-command registered."""
    from twolink_pin import __version__

    parser = argparse.ArgumentParser(
        prog="twolink-ilc",
        description="Iterative learning control of robot arms on Pinocchio.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"twolink_pin.cli.{name}").add_parser(sub)
    return parser


def _quiet_stdout() -> None:
    """Point stdout at the null device, so that the interpreter's last flush of a closed pipe
    prints nothing."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


#: commands (and session actions) that simulate or learn, so compile the kernels
_COMPILING = ("paper", "run", "sweep", "robustness", "record", "simulate")


def _compile_notice(args: argparse.Namespace) -> None:
    """One line on a terminal's stderr before the kernels' first compile on this machine."""
    if getattr(args, "action", args.command) not in _COMPILING or not sys.stderr.isatty():
        return
    from twolink_pin.sim._kernels.compile_notice import NOTICE, kernels_cached

    if not kernels_cached():
        report(args.command, NOTICE)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``twolink-ilc`` console script.

    Returns:
        The process exit status: 0 on success, non-zero with a one-line reason on stderr.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    _compile_notice(args)
    try:
        status = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return status
    except BrokenPipeError:  # `twolink-ilc ... | head`: the reader has all it wants
        _quiet_stdout()
        return 141
    except KeyboardInterrupt:
        report(None, "interrupted")
        return 130
    except (ValueError, RuntimeError, OSError) as exc:
        report(args.command, f"error: {exc}")
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
