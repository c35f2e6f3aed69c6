"""``hil run`` in real time: plant and TCU as two OS processes on one bus; their results merged.

The parent supervises the run: it starts the plant, then the TCU, and watches both and the bus server
(``hil.core.bus.RemoteServer``) until the TCU is done. The first death (a process killed or exiting early,
a bus error) is the run's ``failure``; the survivors run on for ``AFTER_FAILURE_S`` so their records show how
they reacted (the TCU's fail-safe), then are stopped with SIGTERM and write their files. A scenario's ``kill``
faults (``hil.core.node_faults``) are carried out here, with SIGKILL at their node time. ``summary.json`` is
always written, from what the survivors recorded (``signals.csv`` and ``can.blf`` are flushed once a second,
so a dead TCU leaves all but its last second; a figure only a dead node held is null). The children die
with this process (``hil.core.parent_watch``).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field

from hil.core import recorder
from hil.core.bus import REMOTE_TOKEN_ENV, RemoteServer, bus_label, open_bus
from hil.core.config import BenchConfig, BusConfig
from hil.core.config_loader import ConfigError
from hil.core.design_cache import write_tcu_design_file
from hil.core.flood import FloodSender, FloodThread
from hil.core.mf4_export import MF4_FILE, check_log_formats, write_mf4
from hil.core.node_faults import NodeFault
from hil.core.parent_watch import child_environment
from hil.core.signal_log import SIGNALS_FILE
from hil.core.summary import Failure, PlantFacts, RunFacts, build_summary, merge_counts
from hil.core.tcu_assembly import load_tcu_actuator_model
from hil.engines.realtime_plant import PLANT_READY_FILE, PLANT_RESULT_FILE
from hil.engines.realtime_tcu import TCU_RESULT_FILE, TCU_STARTED_FILE

AFTER_FAILURE_S = 1.0  # survivors run on this long after a death: their records show the reaction
POLL_S = 0.02  # how often the parent looks at its children (a failure's time is known to about this)
PLANT_START_TIMEOUT_S = 60.0
# a node that stopped cleanly (exit 0) while the run went on: a Ctrl-C in the terminal reaches the whole process
# group, this parent too, and a node may exit before this process sees its own SIGINT; wait this long for it
# before calling the stop a failure (measured: a race that made a Ctrl-C'd run report "plant exited with code 0")
CLEAN_EXIT_GRACE_S = 1.0
STOP_TIMEOUT_S = 30.0  # a node stopped with SIGTERM writes its files within this, else it is killed
NO_STATISTICS = {"p50": None, "p99": None, "max": None}
NO_TIMING = {"period_us": NO_STATISTICS, "deadline_misses": None, "clock": None, "compute_us": NO_STATISTICS,
             "period_deviation_us": NO_STATISTICS}


def node_command(role: str, bus_args: list[str], config_path: str | None, scenario_arg: str, duration_s: float,
                 out_dir: str) -> list[str]:
    cmd = [sys.executable, "-m", "hil.cli", role, *bus_args, "--scenario", scenario_arg,
           "--duration", f"{duration_s}", "--out", out_dir]
    if config_path:
        cmd += ["--config", config_path]
    return cmd


def rows_of(out_dir: str) -> list[str]:
    with open(os.path.join(out_dir, SIGNALS_FILE), encoding="utf-8") as fh:
        return fh.readlines()[1:]


def _read_json(path: str) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return {}


def _last_log_line(path: str) -> str:
    try:
        with open(path, "rb") as fh:
            lines = [line.strip() for line in fh.read().decode("utf-8", "replace").splitlines() if line.strip()]
    except OSError:
        return ""
    return lines[-1][:200] if lines else ""


def exit_reason(returncode: int, at: str, log_path: str | None = None, reported: str | None = None) -> str:
    """One line on how a process ended: ``process killed by SIGKILL at t=7.31 s``, or its exit code with the
    failure it reported (its result file) or else the last line of its log."""
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"process killed by {name} {at}"
    why = reported or (_last_log_line(log_path) if log_path else "")
    return f"process exited with code {returncode} {at}" + (f": {why}" if why else "")


@dataclass
class Supervisor:
    """The parent's watch over one real-time run: its processes, the scenario's kill faults, the first failure."""

    out_dir: str
    plant: subprocess.Popen
    server: RemoteServer | None = None
    node_faults: tuple[NodeFault, ...] = ()
    tcu: subprocess.Popen | None = None
    failure: Failure | None = None
    failed_at: float | None = None  # time.monotonic() of the failure
    stopping: set = field(default_factory=set)  # the nodes this parent stopped (SIGTERM): not deaths
    killed: dict = field(default_factory=dict)  # summary.json faults_injected: {"NODE:kill": 1} per kill fault
    _t0_wall: float | None = None
    _clean_exits: dict = field(default_factory=dict)  # node -> (time.monotonic(), run time text) of its exit 0

    def run_time_s(self) -> float | None:
        """Seconds since the TCU's first cycle (its t = 0 s), or None before it."""
        if self._t0_wall is None:
            self._t0_wall = _read_json(os.path.join(self.out_dir, TCU_STARTED_FILE)).get("wall_clock_s")
        return None if self._t0_wall is None else time.time() - self._t0_wall

    def at(self) -> str:
        t = self.run_time_s()
        return "before the TCU's first cycle" if t is None else f"at t={t:.2f} s"

    def fail(self, node: str, reason: str) -> None:
        if self.failure is None:
            self.failure = Failure(node, reason)
            self.failed_at = time.monotonic()

    def processes(self) -> dict[str, subprocess.Popen]:
        """The run's processes, the server first: its loss ends both nodes' links, so it is looked at first."""
        procs = {}
        if self.server is not None and self.server.process is not None:
            procs["server"] = self.server.process
        procs["plant"] = self.plant
        if self.tcu is not None:
            procs["tcu"] = self.tcu
        return procs

    def look(self) -> None:
        """Record the first death (the server's before a node's: see ``processes``)."""
        if self.failure is not None:
            return
        for name, proc in self.processes().items():
            code = proc.poll()
            if code is None or name in self.stopping or (name == "tcu" and code == 0):
                continue  # running, stopped by us, or a TCU that finished its run
            at = self.at()
            if code == 0:  # stopped cleanly by itself: a failure only if no interrupt of this run follows
                first_seen, at = self._clean_exits.setdefault(name, (time.monotonic(), at))
                if time.monotonic() - first_seen < CLEAN_EXIT_GRACE_S:
                    continue
            server = self.server.process if self.server is not None else None
            if name != "server" and code > 0 and server is not None and server.poll() is None:
                try:  # a node that lost its link a moment before the dying server is reaped: blame the server
                    server.wait(timeout=0.3)
                    name, proc, code = "server", server, server.returncode
                except subprocess.TimeoutExpired:
                    pass
            log = None if name == "server" else os.path.join(self.out_dir, f"{name}.log")
            result = PLANT_RESULT_FILE if name == "plant" else TCU_RESULT_FILE
            reported = None if name == "server" else _read_json(os.path.join(self.out_dir, result)).get("failure")
            self.fail(name, exit_reason(code, at, log, reported))
            return

    def inject_due_faults(self) -> None:
        t = self.run_time_s()
        if t is None:
            return
        for fault in self.node_faults:
            proc = self.processes().get(fault.node)
            if t >= fault.at_s and proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
                self.killed[f"{fault.node}:{fault.kind}"] = 1
                self.fail(fault.node, f"process killed by SIGKILL at t={t:.2f} s (the scenario's "
                                      f"faults[{fault.index}]: kill at {fault.at_s:g} s)")

    def stop(self, name: str, proc: subprocess.Popen | None) -> None:
        if proc is not None and proc.poll() is None and name not in self.stopping:
            self.stopping.add(name)
            proc.send_signal(signal.SIGTERM)

    def wait_plant_ready(self) -> None:
        ready = os.path.join(self.out_dir, PLANT_READY_FILE)
        deadline = time.monotonic() + PLANT_START_TIMEOUT_S
        while not os.path.exists(ready):
            self.look()
            if self.failure is not None or time.monotonic() > deadline:
                raise RuntimeError(f"plant process did not come up on the bus; see {self.out_dir}/plant.log"
                                   + (f" ({self.failure.node}: {self.failure.reason})" if self.failure else ""))
            time.sleep(0.05)

    def watch_tcu(self, timeout_s: float) -> bool:
        """Until the TCU process ends: look for deaths, inject kill faults, stop the survivors after a failure.
        True if interrupted (Ctrl-C / SIGTERM of this process)."""
        assert self.tcu is not None
        deadline = time.monotonic() + timeout_s
        try:
            while self.tcu.poll() is None:
                self.inject_due_faults()
                self.look()
                now = time.monotonic()
                if self.failed_at is not None and now >= self.failed_at + AFTER_FAILURE_S:
                    self.stop("tcu", self.tcu)
                    if now >= self.failed_at + AFTER_FAILURE_S + STOP_TIMEOUT_S:
                        self.tcu.kill()
                if now > deadline:
                    self.tcu.kill()
                    self.tcu.wait()
                    raise RuntimeError(f"TCU process did not finish within {timeout_s:.0f} s")
                time.sleep(POLL_S)
        except KeyboardInterrupt:
            # a terminal's Ctrl-C reached the TCU too; signal it only if it is still running after a grace time
            try:
                self.tcu.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                self.stopping.add("tcu")
                self.tcu.send_signal(signal.SIGINT)
                self.tcu.wait(timeout=STOP_TIMEOUT_S)
            return True
        self.look()  # the TCU ended: with its run done, or as the first failure (or after the server's)
        return False

    def stop_all(self) -> None:
        """Stop what still runs: the TCU (killed: e.g. a second Ctrl-C while it wrote its files), the plant."""
        if self.tcu is not None and self.tcu.poll() is None:
            self.tcu.kill()
            self.tcu.wait()
        self.stop("plant", self.plant)
        try:
            self.plant.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.plant.kill()
            self.plant.wait()


def run_two_processes(cfg: BenchConfig, scenario, bus_cfg: BusConfig, bus_args: list[str],
                      config_path: str | None, scenario_arg: str, duration_s: float, out_dir: str,
                      server: RemoteServer | None = None,
                      log_formats: tuple[str, ...] = recorder.DEFAULT_LOG_FORMATS) -> dict:
    """``hil run`` in real time: plant and TCU as two OS processes; merge their results into summary.json
    (``status``/``failure`` say whether and how the run failed). ``server``: the bus server to watch.
    ``log_formats``: the TCU process writes the CAN logs (``--log-format``); ``can.mf4`` is made here at the
    end from its can.blf and signals.csv, so a killed TCU's record gets one too.

    The observer is designed here, once, and handed to the TCU process as a file (no scipy in its loop).
    """
    for fault in getattr(scenario, "node_faults", ()):
        if fault.node == "server" and server is None:
            raise ConfigError(f"{scenario.source}: faults[{fault.index}].node: server: this run has no bus server of "
                              "its own to kill (--bus remote starts one)")
    if scenario.controls:  # a lockstep run's third client; in real time a script or panel sends them
        raise ConfigError(f"{scenario.source}: control: scripted overrides run in lockstep (--lockstep); in real "
                          "time send them with 'hil control' (or the dashboard) while the bench runs")
    check_log_formats(log_formats)
    os.makedirs(out_dir, exist_ok=True)
    design_path = os.path.join(out_dir, "observer_design.yaml")
    write_tcu_design_file(cfg, load_tcu_actuator_model, design_path)  # from the design cache where it can
    for stale in (PLANT_READY_FILE, TCU_STARTED_FILE, TCU_RESULT_FILE, PLANT_RESULT_FILE):
        if os.path.exists(os.path.join(out_dir, stale)):
            os.remove(os.path.join(out_dir, stale))
    env = child_environment()  # the nodes die with this process
    if bus_cfg.remote_token:  # in their environment, not on their command lines (a process list shows those)
        env[REMOTE_TOKEN_ENV] = bus_cfg.remote_token
    plant_log = open(os.path.join(out_dir, "plant.log"), "wb")
    tcu_log = open(os.path.join(out_dir, "tcu.log"), "wb")
    plant = subprocess.Popen(node_command("plant", bus_args, config_path, scenario_arg, duration_s + 30.0,
                                          out_dir), stdout=plant_log, stderr=subprocess.STDOUT, env=env)
    supervisor = Supervisor(out_dir, plant, server, tuple(getattr(scenario, "node_faults", ())))
    flood = None
    try:
        supervisor.wait_plant_ready()
        if scenario.floods:  # the foreign sender: a third client on the bus, in this process, paced to the bitrate
            flood = FloodThread(FloodSender(open_bus(bus_cfg), scenario.floods, bus_cfg.bitrate, cfg.tcu.cycle_s),
                                supervisor.run_time_s)
            flood.start()
        supervisor.tcu = subprocess.Popen(
            node_command("tcu", bus_args, config_path, scenario_arg, duration_s, out_dir)
            + ["--observer-design", design_path, "--log-format", ",".join(recorder.streamed_formats(log_formats))],
            stdout=tcu_log, stderr=subprocess.STDOUT, env=env)
        interrupted = supervisor.watch_tcu(duration_s + 120.0)
    finally:
        if flood is not None:
            flood.stop()
            flood.sender.shutdown()
        supervisor.stop_all()
        plant_log.close()
        tcu_log.close()
    injected = {**supervisor.killed, **(flood.sender.counts() if flood is not None else {})}
    summary = merge_results(cfg, scenario, bus_cfg, duration_s, out_dir, interrupted, supervisor.failure, injected)
    can_log = os.path.join(out_dir, recorder.CAN_LOG_FILE)
    if recorder.MF4_FORMAT in log_formats and os.path.exists(can_log):  # from what the TCU recorded
        write_mf4(os.path.join(out_dir, MF4_FILE), can_log, os.path.join(out_dir, SIGNALS_FILE),
                  t0_s=_read_json(os.path.join(out_dir, TCU_STARTED_FILE)).get("wall_clock_s"))
    return summary


def merge_results(cfg: BenchConfig, scenario, bus_cfg: BusConfig, duration_s: float, out_dir: str,
                  interrupted: bool, failure: Failure | None, killed: dict | None = None) -> dict:
    """summary.json from the nodes' result files and the TCU's signals.csv, whichever of them exist;
    ``killed``: the kill faults carried out (``faults_injected`` counts them beside the wire's)."""
    signals_path = os.path.join(out_dir, SIGNALS_FILE)
    if not os.path.exists(signals_path):
        raise RuntimeError(f"the TCU recorded nothing ({failure.node}: {failure.reason})" if failure else
                           f"the TCU recorded nothing; see {out_dir}/tcu.log")
    tcu_result = _read_json(os.path.join(out_dir, TCU_RESULT_FILE))  # {} if the TCU was killed
    plant_result = _read_json(os.path.join(out_dir, PLANT_RESULT_FILE))  # {} if the plant was killed
    expected_cycles = int(round(duration_s / cfg.tcu.cycle_s))
    signals = recorder.read_signals_csv(signals_path)
    cycles = int(signals["t_s"].size)
    if interrupted or failure is not None:
        duration_s = round(cycles * cfg.tcu.cycle_s, 2)
    timing = tcu_result.get("timing", NO_TIMING)
    misses = timing.get("deadline_misses") or 0
    receive = [r for r in (tcu_result.get("receive"), plant_result.get("receive")) if r is not None]
    facts = RunFacts(
        scenario=scenario.name, mode="realtime", bus=bus_label(bus_cfg), duration_s=duration_s,
        timing=timing,
        frames=recorder.frame_statistics(tcu_result.get("tx", 0) + plant_result.get("tx", 0), receive,
                                         tcu_result.get("saturated", 0) + plant_result.get("saturated", 0)),
        e2e=tcu_result.get("e2e"), diagnosis=tcu_result.get("diagnosis"),
        faults_injected=merge_counts(tcu_result.get("faults_injected", {}), plant_result.get("faults_injected", {}),
                                     killed or {}),
        interrupted=interrupted and failure is None, expected_cycles=expected_cycles,
        # cycles skipped after a stall are deadline misses, not a stopped TCU
        incomplete=(not interrupted) and (cycles + int(misses) < expected_cycles - 1),
        plant=PlantFacts(ticks=plant_result.get("ticks"), timing=plant_result.get("timing")),
        failure=failure, drive_cycle=scenario.drive_cycle)
    summary = build_summary(facts, signals)
    recorder.write_json(os.path.join(out_dir, "summary.json"), summary)
    return summary
