"""The ``relopush`` command: one sub-command per job, each a thin shell over library functions.

Errors caused by input (bad files, unknown names, bad flags) print one line, ``relopush: error: ...``, and exit
with status 2; ``scenario check`` exits 1 when it finds problems. No traceback reaches the user for bad input, nor
for a file system that refuses (permission denied, a read-only folder, a full disk): ``relopush: error: PATH:
reason``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from relopush_env.errors import RelopushError
from scripts import (
    demos_cmd,
    evaluate_cmd,
    families_cmd,
    learning_cmd,
    microbench_cmd,
    plan_cmd,
    run_cmd,
    scenario_cmd,
    train_sac_cmd,
    validate_cmd,
)

#: Modules that contribute sub-commands, in the order ``--help`` lists them.
COMMANDS = (scenario_cmd, families_cmd, plan_cmd, validate_cmd, run_cmd, learning_cmd, train_sac_cmd, demos_cmd,
            evaluate_cmd, microbench_cmd)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``relopush`` with every sub-command."""
    parser = argparse.ArgumentParser(
        prog="relopush",
        description="Multi-object rearrangement with a car-like robot pusher: scenarios, planning, physics.",
        epilog="Run 'relopush COMMAND --help' for the flags of a command.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in COMMANDS:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``relopush`` with ``argv`` (default: the process arguments) and return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status: int = args.handler(args)
    except RelopushError as exc:
        print(f"relopush: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("relopush: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (e.g. `| head`): stop quietly, like other command-line tools.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except OSError as exc:
        # Outputs are written through relopush_env.files (OutputError, a RelopushError); this catches what a
        # library writes or reads directly.
        print(f"relopush: error: {os_error_line(exc)}", file=sys.stderr)
        return 2
    return status


def os_error_line(exc: OSError) -> str:
    """``PATH: reason`` of a file system error (``reason`` alone when it names no file)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    return f"{exc.filename}: {reason}" if exc.filename is not None else reason


if __name__ == "__main__":
    sys.exit(main())
