"""``hil`` command line: one entry point; each subcommand is a module of ``hil.commands``.

Exit codes: 0 success, 1 a run that failed or a test command's failed checks (``EXIT_CODES_HELP``), 2 bad
input (config, arguments, files). Errors print one line ``error: ...``; ``--debug`` shows the traceback instead.

Each command module adds its own arguments (``add_arguments(parser)``) to the parser made here from
``COMMANDS`` (its name and help line). A command is imported by name only when it runs (as python-can finds
its backends), so a process imports what its command needs and nothing more: ``hil tcu`` loads neither the
plant nor scipy, and ``hil --help`` no command at all.
"""
from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading

import hil.core.python_can  # noqa: F401  # first: python-can with its MF4 support (asammdf) loaded on first use
from hil.commands.common import EXIT_BAD_INPUT, EXIT_CHECKS_FAILED, Parser, UsageError
from hil.core.config_loader import ConfigError
from hil.core.extras import MissingExtraError

EXIT_CODES_HELP = """exit codes:
  0    success (a Ctrl-C'd real-time run too: status "interrupted", its data kept)
  1    a run that failed (summary.json status "failed": a node, the server or the bus died), or a test command's
       failed checks (test-scenarios, batch, study); hil run records its scenario's checks and exits 0
  2    bad input: config, scenario, arguments, files, a bus or driver that cannot be opened
  130  interrupted before a run started, or a lockstep run stopped by Ctrl-C
"""

# subcommand -> (module in hil.commands, its one-line help), in the order of ``hil --help``; the overview is built
# from this table alone, so ``hil --help`` imports no command (1.25 s with all of them, scipy's optimiser too)
COMMANDS = {
    "run": ("run", "run plant and TCU (two processes, or --lockstep in one)"),
    "plant": ("plant", "run the plant node alone in real time"),
    "tcu": ("tcu", "run the TCU emulator node alone in real time"),
    "plant-check": ("plant_check", "measure the actuator: map, hysteresis, step response"),
    "identify": ("identify", "identify the actuator model (paper Sec. 3) -> model.yaml"),
    "design-observer": ("design_observer", "design the robust observer (paper Sec. 4)"),
    "study": ("study", "batch studies: 'paper' (Sec. 5 scenarios), 'montecarlo', 'tradeoff', 'diagnosis'"),
    "replay": ("replay", "run the TCU's estimators on a recorded CAN log -> run directory"),
    "test-scenarios": ("test_scenarios", "run scenarios as test cases (their checks:) -> JUnit XML"),
    "bench": ("bench", "how fast the bench runs here: lockstep, batch, real time, start-up"),
    "report": ("report", "a readable report of a run directory -> RUN_DIR/report.md, report.html "
                         "(self-contained), report.png"),
    "batch": ("batch", "a grid of lockstep runs from a plan, in parallel -> batch.json, batch.csv"),
    "control": ("control", "override target slip / throttle / grade / gear of the running bench "
                           "(BENCH_Control over CAN)"),
}


def _requested_command(argv: list[str]) -> str | None:
    """The subcommand named on the command line (the first argument that is not an option), if known; None
    when ``-h``/``--help`` comes first (``hil --help run``: the overview of every command)."""
    for arg in argv:
        if arg in ("-h", "--help"):
            return None
        if not arg.startswith("-"):
            return arg if arg in COMMANDS else None
    return None


def build_parser(only: str | None = None, overview: bool = False) -> Parser:
    """The ``hil`` parser with every subcommand, or with ``only`` that one registered (its module's
    ``add_arguments``); ``overview``: every subcommand by name and help line only, no module imported (what
    ``hil --help`` and a command line without a known command need)."""
    parser = Parser(prog="hil", description="TCC pressure-observer HIL bench over CAN", epilog=EXIT_CODES_HELP,
                    formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-d", "--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name, (module, summary) in COMMANDS.items():
        if overview:
            sub.add_parser(name, help=summary, add_help=False)
        elif only is None or name == only:
            importlib.import_module(f"hil.commands.{module}").add_arguments(sub.add_parser(name, help=summary))
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = _requested_command(argv)
    parser = build_parser(command) if command else build_parser(overview=True)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or argparse's one-line usage error (exit 2)
        return int(exc.code or 0)
    previous = signal.signal(signal.SIGTERM, _sigterm_as_interrupt)  # a killed run stops like Ctrl-C
    # Ctrl-C raises KeyboardInterrupt even where SIGINT came in ignored (a shell's background job does that):
    # the nodes handle SIGINT themselves, so the parent of a real-time run must too, or it would take their
    # clean stop on a Ctrl-C for a failure (measured: "tcu: stopped after 82 of 6000 cycles")
    previous_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ConfigError, UsageError, ValueError, OSError, MissingExtraError) as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # a run that failed on its way: one line, the traceback only with --debug
        if args.debug:
            raise
        print(f"error: {type(exc).__name__}: {exc} (run with --debug for the traceback)", file=sys.stderr)
        return EXIT_CHECKS_FAILED
    finally:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous)
            signal.signal(signal.SIGINT, previous_int)


def _sigterm_as_interrupt(signum, frame):
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
