"""``hil run``: plant and TCU, as two processes on a bus in real time, or ``--lockstep`` in one.

``--bus remote`` starts the bench's python-can-remote server (a free loopback port unless ``--remote-url``
names one; printed); ``-i remote -c URL`` (or python-can's config / ``CAN_INTERFACE``) joins a running one.
Exit 1, with one line naming the node and the reason, when the run failed (``summary.json`` → ``status``).
"""
from __future__ import annotations

import os
import sys
from dataclasses import replace

from hil.commands.common import (
    EXIT_CHECKS_FAILED,
    EXIT_OK,
    UsageError,
    add_bus_options,
    add_common,
    add_log_format_option,
    bus_args_for_child,
    bus_config_from_args,
    default_out_dir,
    load_run_inputs,
    log_formats_from_args,
    print_summary,
    removed_if_refused,
)
from hil.core import recorder
from hil.core.bus import (
    RemoteServer,
    bus_label,
    check_remote_server,
    interface_exists,
    open_bus,
    socketcan_available,
)
from hil.core.checks import evaluate
from hil.core.config import load_bench_config
from hil.core.dashboard import bench_dashboard
from hil.core.report_files import write_report
from hil.core.run_report import SUMMARY_FILE
from hil.core.status_line import WATCHABLE_INTERFACES, live_status
from hil.core.summary import CHECKS_KEY, STATUS_FAILED
from hil.engines.lockstep import run_lockstep
from hil.engines.two_process import run_two_processes


def cmd_run(args) -> int:
    cfg, scenario = load_run_inputs(args, load_bench_config)
    out = args.out or default_out_dir()
    with removed_if_refused(out):  # a start refused on bad input leaves no run directory behind
        return _run(args, cfg, scenario, out)


def _run(args, cfg, scenario, out: str) -> int:
    log_formats = log_formats_from_args(args) or recorder.DEFAULT_LOG_FORMATS
    if args.lockstep:
        if args.dashboard:  # a lockstep run is over in seconds, in one process: nothing live to watch or steer
            raise UsageError("--dashboard shows a real-time run live; --lockstep runs faster than real time in one "
                             "process (watch its result with 'hil report OUT'); drop one of them")
        if args.bus not in (None, "virtual") or getattr(args, "interface", None):
            raise UsageError("--lockstep runs both nodes on the in-process lockstep bus (or with --bus virtual "
                             "python-can's virtual buses); drop --bus/-i")
        # refuses a scenario that kills a node (it has no process)
        result = run_lockstep(cfg, scenario, out, bus="virtual" if args.bus == "virtual" else "lockstep",
                              progress=not args.quiet, log_formats=log_formats)
        summary = result.summary
    else:
        bus_cfg = bus_config_from_args(args, cfg.bus)
        if bus_cfg.interface == "virtual":
            raise UsageError("python-can 'virtual' is in-process only: two processes cannot share it "
                             "(no bus given: use --lockstep, --bus remote, --bus vcan0 or -i/-c/-b)")
        if args.dashboard and bus_cfg.interface not in WATCHABLE_INTERFACES:
            raise UsageError(f"--dashboard listens on the bus with a handle of its own: not on interface "
                             f"{bus_cfg.interface} (its driver may give a channel to one handle only); "
                             f"use --bus remote or SocketCAN")
        if bus_cfg.interface == "socketcan":
            ok, why = socketcan_available()
            if not ok:
                raise UsageError(f"--bus {bus_cfg.channel}: {why}; use --bus remote")
            if not interface_exists(bus_cfg.channel):
                raise UsageError(f"--bus {bus_cfg.channel}: no such network interface "
                                 f"(ip link add dev {bus_cfg.channel} type vcan; ip link set up {bus_cfg.channel})")
        if bus_cfg.interface == "remote" and args.bus == "remote":  # the bench serves its own bus
            os.makedirs(out, exist_ok=True)
            with RemoteServer(bus_cfg, log_path=os.path.join(out, "remote-server.log")) as server:
                bus_cfg = replace(bus_cfg, remote_url=server.url)
                print(f"bus: python-can-remote server on {server.url}"
                      + (" (clients need the token)" if bus_cfg.remote_token else ""), flush=True)
                with live_status(bus_cfg, cfg.tcu.cycle_s, scenario.duration_s, enabled=not args.quiet) as monitor, \
                        bench_dashboard(bus_cfg, cfg.tcu.cycle_s, scenario.duration_s, monitor, enabled=args.dashboard):
                    summary = run_two_processes(cfg, scenario, bus_cfg, bus_args_for_child(args, bus_cfg),
                                                args.config, args.scenario, scenario.duration_s, out, server=server,
                                                log_formats=log_formats)
        else:  # SocketCAN, another interface, or a python-can-remote server that runs already (-i remote -c URL)
            if bus_cfg.interface not in ("remote", "socketcan"):
                # open and close it here first: a missing driver or device is the driver's own one-line error
                # and exit 2, not a plant process that "did not come up" (its log held the reason)
                open_bus(bus_cfg).shutdown()
            if bus_cfg.interface == "remote":
                check_remote_server(bus_cfg)
                print(f"bus: joining the python-can-remote server on {bus_cfg.remote_url}", flush=True)
            with live_status(bus_cfg, cfg.tcu.cycle_s, scenario.duration_s, enabled=not args.quiet) as monitor, \
                    bench_dashboard(bus_cfg, cfg.tcu.cycle_s, scenario.duration_s, monitor, enabled=args.dashboard):
                summary = run_two_processes(cfg, scenario, bus_cfg, bus_args_for_child(args, bus_cfg), args.config,
                                            args.scenario, scenario.duration_s, out, log_formats=log_formats)
        summary.setdefault("bus", bus_label(bus_cfg))
    print_summary(summary, out, log_formats)
    if scenario.checks:
        outcomes = [(check.describe(), evaluate(check, summary)) for check in scenario.checks]
        failed = [message for _, message in outcomes if message]
        print(f"scenario checks: {len(outcomes) - len(failed)} of {len(outcomes)} passed"
              + (f"; {'; '.join(failed)}" if failed else ""))
        # the verdicts belong to the run's record (hil report shows them); summary.json gains "checks"
        summary[CHECKS_KEY] = [{"check": name, "passed": message is None, "message": message}
                             for name, message in outcomes]
        if os.path.isfile(os.path.join(out, SUMMARY_FILE)):
            recorder.write_json(os.path.join(out, SUMMARY_FILE), summary)
    if args.report and os.path.isdir(out):
        print(f"report: {', '.join(write_report(out))} in {out}/")
    failure = summary.get("failure")
    if summary.get("status") == STATUS_FAILED and failure:
        print(f"error: run failed: {failure['node']}: {failure['reason']} (summary.json and what the "
              f"survivors recorded are in {out}/)", file=sys.stderr)
        return EXIT_CHECKS_FAILED
    return EXIT_OK


def add_arguments(p) -> None:
    p.add_argument("--lockstep", action="store_true", help="one process, simulated clock, the in-process "
                                                                 "lockstep bus (--bus virtual: python-can's)")
    p.add_argument("--report", action="store_true", help="write report.md, report.html and report.png into the "
                                                         "run directory at the end (as 'hil report OUT')")
    p.add_argument("--quiet", action="store_true", help="no live status line during a real-time run (it is "
                                                        "drawn by a passive listener on the bus, outside the "
                                                        "nodes), no progress line in lockstep")
    p.add_argument("--dashboard", action="store_true", help="serve a live dashboard of the real-time run on "
                   "127.0.0.1 (a free port; the URL is printed): strip charts and controls that send BENCH_Control")
    add_common(p)
    add_log_format_option(p)
    add_bus_options(p)
    p.set_defaults(func=cmd_run)
