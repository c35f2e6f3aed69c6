"""What the commands share: exit codes, usage errors, bus options, scenario arguments, the summary print."""
from __future__ import annotations

import argparse
import contextlib
import datetime
import os
import shutil
import sys
from dataclasses import replace

import can
import can.cli
import can.util

from hil.core.bus import REMOTE_TOKEN_ENV, parse_bus_choice
from hil.core.config_loader import ConfigError
from hil.core.extras import require
from hil.core.recorder import DEFAULT_LOG_FORMATS, LOG_FORMATS, MF4_FORMAT, parse_log_formats
from hil.core.scenario import duration_problem, load_scenario, with_duration

EXIT_OK, EXIT_CHECKS_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class UsageError(ValueError):
    """Bad command-line arguments."""


class Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"error: {message}\n")


def default_out_dir() -> str:
    return os.path.join("runs", datetime.datetime.now().strftime("%Y%m%d-%H%M%S"))


# what a refused start raises (the CLI's exit 2) and what a run that started has written
REFUSALS = (ConfigError, UsageError, ValueError, OSError)
RUN_DATA_FILES = ("signals.csv", "can.blf", "summary.json")


@contextlib.contextmanager
def removed_if_refused(out_dir: str):
    """Run a command that writes ``out_dir``: if it is refused (bad input, ``REFUSALS``) before its run
    started (no ``RUN_DATA_FILES`` written), the directory is removed again, if this command created it.
    A directory that existed before, or one holding a run's data, is left as it is."""
    existed = os.path.exists(out_dir)
    try:
        yield out_dir
    except REFUSALS:
        if not existed and os.path.isdir(out_dir) and not any(
                os.path.exists(os.path.join(out_dir, name)) for name in RUN_DATA_FILES):
            shutil.rmtree(out_dir, ignore_errors=True)
        raise


# -- bus selection ---------------------------------------------------------------------------------
def add_bus_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bus", help="vcan0 (or any SocketCAN channel), virtual, or remote "
                                      "(python-can-remote server on 127.0.0.1)")
    parser.add_argument("--remote-url", help="python-can-remote URL: where 'hil run --bus remote' serves (default: "
                                             "a free loopback port, printed), or the server a node joins "
                                             "(default ws://127.0.0.1:54701)")
    parser.add_argument("--remote-token", help=f"python-can-remote token: the bench's server admits only clients "
                                               f"that know it (or {REMOTE_TOKEN_ENV}, or bus.remote_token)")
    can.cli.add_bus_arguments(parser, group_title="python-can bus (any interface: -i/-c/-b)")


def bus_config_from_args(args, base):
    """BusConfig from ``--bus`` / ``-i -c -b`` / python-can config files and CAN_* variables."""
    cfg = base
    if getattr(args, "remote_url", None):
        cfg = replace(cfg, remote_url=args.remote_url)
    token = getattr(args, "remote_token", None) or os.environ.get(REMOTE_TOKEN_ENV)
    if token:
        cfg = replace(cfg, remote_token=token)
    interface = getattr(args, "interface", None)
    channel = getattr(args, "channel", None)
    for flag in ("fd", "data_bitrate", "timing", "bus_kwargs"):
        if getattr(args, flag, None) is not None:
            raise UsageError(f"--{flag.replace('_', '-')} is not supported by the bench yet (classic CAN, "
                             "500 kbit/s); use -i/-c/-b or a python-can config file")
    if args.bus and interface:
        raise UsageError("give either --bus or -i/--interface, not both")
    if args.bus:
        return parse_bus_choice(args.bus, cfg)
    if interface:
        bitrate = getattr(args, "bitrate", None) or cfg.bitrate
        if interface == "remote":  # joins a running python-can-remote server: the channel is its URL
            return replace(cfg, interface="remote", remote_url=_remote_join_url(channel, "-c/--channel"),
                           bitrate=bitrate)
        return replace(cfg, interface=interface, channel=channel or cfg.channel, bitrate=bitrate)
    if channel:
        raise UsageError("-c/--channel needs -i/--interface (or use --bus)")
    try:
        found = can.util.load_config()  # python-can config files and CAN_INTERFACE / CAN_CHANNEL
    except (can.CanInterfaceNotImplementedError, ValueError):
        found = {}
    if found.get("interface") == "remote":
        return replace(cfg, interface="remote", remote_url=_remote_join_url(found.get("channel"), "CAN_CHANNEL"),
                       bitrate=int(found.get("bitrate") or cfg.bitrate))
    if found.get("interface"):
        return replace(cfg, interface=found["interface"], channel=str(found.get("channel") or cfg.channel),
                       bitrate=int(found.get("bitrate") or cfg.bitrate))
    return cfg


def _remote_join_url(channel, where: str) -> str:
    if not channel or "://" not in str(channel):
        raise UsageError(f"interface remote joins a running python-can-remote server: {where} must be its URL "
                         f"(ws://127.0.0.1:PORT), got {channel!r}; --bus remote starts the bench's own server")
    return str(channel)


def bus_args_for_child(args, bus_cfg) -> list[str]:
    if bus_cfg.interface == "remote":
        return ["--bus", "remote", "--remote-url", bus_cfg.remote_url]
    if bus_cfg.interface == "socketcan":
        return ["--bus", bus_cfg.channel]
    return ["-i", bus_cfg.interface, "-c", bus_cfg.channel, "-b", str(bus_cfg.bitrate)]


def add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    parser.add_argument("--scenario", default="slip-steps", help="scenario name (configs/scenarios/) or file")
    parser.add_argument("--duration", type=float, help="seconds to run, finite and >= one 10 ms cycle "
                                                       "(default: the scenario's)")
    parser.add_argument("--out", help="run directory for summary.json, signals.csv, can.blf "
                                      "(default runs/<timestamp>/)")


def add_log_format_option(parser: argparse.ArgumentParser, default: tuple[str, ...] | None = DEFAULT_LOG_FORMATS,
                          default_text: str = "blf") -> None:
    parser.add_argument("--log-format", default=",".join(default) if default else None,
                        help=f"CAN logs to write into the run directory, comma-separated, any of "
                             f"{', '.join(LOG_FORMATS)}: can.blf (Vector BLF), can.asc (Vector ASC), can.log "
                             f"(candump -L) as the run goes; can.mf4 (ASAM MDF 4: the frames, every DBC signal "
                             f"decoded and the signals.csv columns, with units) made at the end from can.blf "
                             f"(written too) and signals.csv, needs the mf4 extra (default: {default_text})")


def log_formats_from_args(args) -> tuple[str, ...]:
    """``--log-format`` as a tuple (empty: no CAN log); a bad name is a ``UsageError``, ``mf4`` without asammdf
    a ``MissingExtraError`` naming the extra, both before anything runs."""
    text = getattr(args, "log_format", None)
    if not text:
        return ()
    try:
        formats = parse_log_formats(text)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if MF4_FORMAT in formats:
        require("asammdf", "--log-format mf4")
    return formats


def load_run_inputs(args, load_config):
    """(config, scenario) from ``--config``, ``--scenario``, ``--duration``; the duration (flag or scenario
    file) finite and at least one TCU cycle, checked before anything is written."""
    cfg = load_config(args.config)
    if args.duration is not None:
        problem = duration_problem(args.duration, cfg.tcu.cycle_s)
        if problem:
            raise UsageError(f"--duration: {problem}")
    scenario = with_duration(load_scenario(args.scenario), args.duration)
    problem = duration_problem(scenario.duration_s, cfg.tcu.cycle_s)
    if problem:
        raise ConfigError(f"{scenario.source}: duration_s: {problem}")
    return cfg, scenario


def print_summary(summary: dict, out: str, log_formats: tuple[str, ...] = DEFAULT_LOG_FORMATS) -> None:
    pe, se, tm, fr = (summary["pressure_error_bar"], summary["slip_error_rpm"], summary["timing"],
                      summary["frames"])

    def fmt(x, spec=".3f"):
        return "n/a" if x is None else format(x, spec)

    print(f"scenario {summary['scenario']}  mode {summary['mode']}  bus {summary['bus']}  "
          f"status {summary.get('status', 'n/a')}")
    period = tm.get("period_us") or {}  # null figures: a TCU that died before it reported them
    print(f"cycles {summary['cycles']} in {summary['duration_s']:.1f} s  "
          f"period p50/p99/max {fmt(period.get('p50'), '.0f')}/{fmt(period.get('p99'), '.0f')}/"
          f"{fmt(period.get('max'), '.0f')} us  deadline misses {fmt(tm.get('deadline_misses'), 'd')}")
    print(f"frames tx {fr['tx']} rx {fr['rx']} rejected {fr['rejected']}  lost {fr.get('lost', 0)}")
    print(f"slip error rms {fmt(se['rms'], '.1f')} rpm (after {se.get('from_s', 0)} s), steady "
          f"{fmt(se.get('steady_rms'), '.2f')} rpm ({se.get('steady_after_step_s', 0)} s after a target change)  "
          f"pressure error rms {fmt(pe['rms'])} bar, max {fmt(pe['max_abs'])} bar")
    logs = [f"can.{name}" for name in LOG_FORMATS if name in log_formats or (name == "blf" and MF4_FORMAT in log_formats)]
    print(f"results in {out}/ (summary.json, signals.csv, {', '.join(logs)})")
    if summary.get("status") == "interrupted":
        print(f"interrupted after {summary['cycles']} cycles: what ran until then is kept in {out}/")
    for warning in summary.get("warnings") or ():  # what the bus did that the scenario did not ask for
        print(f"warning: {warning}", file=sys.stderr)
