"""``hil run`` in real time: plant and TCU as two OS processes on one bus; their results merged."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

from hil.core import recorder
from hil.core.bus import bus_label
from hil.core.config import BenchConfig, BusConfig
from hil.core.observer_design_setup import design_all_gears, luenberger_designs, write_designs
from hil.core.summary import PlantFacts, RunFacts, build_summary, merge_counts
from hil.core.tcu_assembly import load_tcu_actuator_model
from hil.engines.realtime_plant import PLANT_READY_FILE, PLANT_RESULT_FILE
from hil.engines.realtime_tcu import TCU_RESULT_FILE


def node_command(role: str, bus_args: list[str], config_path: str | None, scenario_arg: str, duration_s: float,
                 out_dir: str) -> list[str]:
    cmd = [sys.executable, "-m", "hil.cli", role, *bus_args, "--scenario", scenario_arg,
           "--duration", f"{duration_s}", "--out", out_dir]
    if config_path:
        cmd += ["--config", config_path]
    return cmd


def _wait_tcu(tcu: subprocess.Popen, timeout_s: float) -> bool:
    """Wait for the TCU process; on Ctrl-C let it finish its files (it got SIGINT too). True if interrupted."""
    try:
        tcu.wait(timeout=timeout_s)
        return False
    except KeyboardInterrupt:
        # a terminal's Ctrl-C reached the TCU too; signal it only if it is still running after a grace time
        try:
            tcu.wait(timeout=3.0)
        except subprocess.TimeoutExpired:
            tcu.send_signal(signal.SIGINT)
            tcu.wait(timeout=30)
        return True
    except subprocess.TimeoutExpired:
        tcu.kill()
        tcu.wait()
        raise RuntimeError(f"TCU process did not finish within {timeout_s:.0f} s") from None


def rows_of(out_dir: str) -> list[str]:
    with open(os.path.join(out_dir, "signals.csv"), encoding="utf-8") as fh:
        return fh.readlines()[1:]


def run_two_processes(cfg: BenchConfig, scenario, bus_cfg: BusConfig, bus_args: list[str],
                      config_path: str | None, scenario_arg: str, duration_s: float, out_dir: str) -> dict:
    """``hil run`` in real time: plant and TCU as two OS processes; merge their results into summary.json.

    The observer is designed here, once, and handed to the TCU process as a file (no scipy in its loop).
    """
    os.makedirs(out_dir, exist_ok=True)
    design_path = os.path.join(out_dir, "observer_design.yaml")
    model = load_tcu_actuator_model(cfg)
    write_designs(design_path, design_all_gears(cfg, model), cfg, luenberger_designs(cfg, model))
    plant_log = open(os.path.join(out_dir, "plant.log"), "wb")
    tcu_log = open(os.path.join(out_dir, "tcu.log"), "wb")
    ready = os.path.join(out_dir, PLANT_READY_FILE)
    if os.path.exists(ready):
        os.remove(ready)
    plant = subprocess.Popen(node_command("plant", bus_args, config_path, scenario_arg, duration_s + 30.0,
                                          out_dir), stdout=plant_log, stderr=subprocess.STDOUT)
    tcu = None
    try:
        deadline = time.monotonic() + 60.0
        while not os.path.exists(ready):
            if plant.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"plant process did not come up on the bus; see {out_dir}/plant.log")
            time.sleep(0.05)
        tcu = subprocess.Popen(node_command("tcu", bus_args, config_path, scenario_arg, duration_s, out_dir)
                               + ["--observer-design", design_path], stdout=tcu_log, stderr=subprocess.STDOUT)
        interrupted = _wait_tcu(tcu, duration_s + 120.0)
    finally:
        if tcu is not None and tcu.poll() is None:  # e.g. a second Ctrl-C while it was finishing its files
            tcu.kill()
            tcu.wait()
        if plant.poll() is None:
            plant.send_signal(signal.SIGTERM)
        try:
            plant.wait(timeout=10)
        except subprocess.TimeoutExpired:
            plant.kill()
            plant.wait()
        plant_log.close()
        tcu_log.close()
    if tcu.returncode != 0 and not (interrupted and os.path.exists(os.path.join(out_dir, TCU_RESULT_FILE))):
        raise RuntimeError(f"TCU process exited with {tcu.returncode}; see {out_dir}/tcu.log")
    expected_cycles = int(round(duration_s / cfg.tcu.cycle_s))
    if interrupted:
        duration_s = round(len(rows_of(out_dir)) * cfg.tcu.cycle_s, 2)
    with open(os.path.join(out_dir, TCU_RESULT_FILE)) as fh:
        tcu_result = json.load(fh)
    plant_path = os.path.join(out_dir, PLANT_RESULT_FILE)
    plant_result = {}
    if os.path.exists(plant_path):
        with open(plant_path, encoding="utf-8") as fh:
            plant_result = json.load(fh)
    signals = recorder.read_signals_csv(os.path.join(out_dir, "signals.csv"))
    cycles = int(signals["t_s"].size)
    facts = RunFacts(
        scenario=scenario.name, mode="realtime", bus=bus_label(bus_cfg), duration_s=duration_s,
        timing=tcu_result["timing"],
        frames=recorder.frame_statistics(tcu_result["tx"] + plant_result.get("tx", 0),
                                         [tcu_result["receive"], plant_result.get("receive", {})],
                                         tcu_result.get("saturated", 0) + plant_result.get("saturated", 0)),
        e2e=tcu_result.get("e2e"), diagnosis=tcu_result.get("diagnosis"),
        faults_injected=merge_counts(tcu_result.get("faults_injected", {}), plant_result.get("faults_injected", {})),
        interrupted=interrupted, expected_cycles=expected_cycles,
        # cycles skipped after a stall are deadline misses, not a stopped TCU
        incomplete=(not interrupted) and (cycles + int(tcu_result["timing"]["deadline_misses"]) < expected_cycles - 1),
        plant=PlantFacts(ticks=plant_result.get("ticks"), timing=plant_result.get("timing")))
    summary = build_summary(facts, signals)
    recorder.write_json(os.path.join(out_dir, "summary.json"), summary)
    return summary
