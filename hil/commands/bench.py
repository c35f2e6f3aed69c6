"""``hil bench [--quick] --json FILE``: how fast the bench runs on this machine, every figure in one run.

Measures, each repeated and reported as median (and min / max): a lockstep run of the ``slip-steps``
scenario with its run directory written (CAN encode/decode, E2E, ``signals.csv`` and ``can.blf``: wall time,
real-time factor = simulated / wall seconds), and the parts of one 10 ms cycle — the plant's 1 ms step (its
9-state actuator alone too), the TCU's cycle (CAN in, E2E supervision, controller, predictor and observers,
CAN out; with the plant's frames waiting on a python-can ``virtual`` bus) and one frame's E2E encode + check +
decode. Then the throughput of the Monte Carlo path (``hil study montecarlo``'s runs on the batch engine,
``hil.engines.batch``, on the local process pool: vehicle-seconds per wall-second), ``hil run --lockstep --duration 1`` start to exit, and the real-time
figures (``hil.studies.realtime_bench``): the bare 100 Hz loop's |period deviation| and, right after it, a
real-time run over ``--bus remote`` (the TCU's |period deviation| and deadline misses, TCU and plant compute
time per cycle, start-up to the first frame). The headline keys sit at the top level of the JSON
(``HEADLINE_KEYS``). Wall-clock figures depend on the machine and its load: compare ratios and medians on one
machine, never absolute times across machines (the tests do not assert them).
"""
from __future__ import annotations

import dataclasses
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter

import can

from hil.core import recorder
from hil.core.config import load_bench_config
from hil.core.extras import require
from hil.core.plant_assembly import build_plant_node
from hil.core.scenario import load_scenario
from hil.core.signal_log import SignalStore
from hil.core.tcu_assembly_with_design import build_tcu_node
from hil.engines.batch import BATCH_ENGINE
from hil.engines.lockstep import run_lockstep
from hil.studies.paper import montecarlo_draws, montecarlo_jobs
from hil.studies.realtime_bench import floor_and_realtime
from plant_sim.actuator_stepper import ActuatorStepper
from tcc_can.codec import Codec

LOCKSTEP_SCENARIO = "slip-steps"
BATCH_SCENARIO = "paper-combined"  # hil study montecarlo's default
# the figures a reader looks for first, at the top level (dotted: a key of a nested {p50, p99, max})
HEADLINE_KEYS = ("lockstep_speed_x", "batch_vehicle_s_per_s", "rt_period_dev_us.p99", "floor_period_dev_us.p99",
                 "rt_to_floor_p99_ratio", "rt_deadline_miss_ratio", "tcu_compute_us.p99", "plant_compute_us.p99",
                 "startup_to_first_frame_s", "lockstep_start_to_exit_s.median")


def _stats(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "n": len(values)}


def _per_call_us(fn, calls: int, repeats: int) -> dict:
    """Median over ``repeats`` of the mean µs per call of ``fn`` over ``calls`` calls."""
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        out.append((time.perf_counter() - start) / calls * 1e6)
    return _stats(out)


def bench_lockstep(cfg, duration_s: float, repeats: int, work_dir: str) -> dict:
    """The full closed loop in lockstep with its run directory written (signals.csv, can.blf, summary.json)."""
    scenario = dataclasses.replace(load_scenario(LOCKSTEP_SCENARIO), duration_s=duration_s)
    walls, summary = [], {}
    for k in range(repeats):
        start = time.perf_counter()
        summary = run_lockstep(cfg, scenario, os.path.join(work_dir, f"lockstep-{k}")).summary
        walls.append(time.perf_counter() - start)
    wall = _stats(walls)
    return {"scenario": LOCKSTEP_SCENARIO, "sim_s": duration_s, "wall_s": wall, "logging": "signals.csv, can.blf",
            "realtime_factor": {"median": duration_s / wall["median"], "min": duration_s / wall["max"],
                                "max": duration_s / wall["min"]},
            "tcu_compute_us": summary["timing"]["compute_us"], "plant_compute_us": summary["plant"]["timing"]["compute_us"]}


def bench_batch(cfg, config_path: str | None, draws: int, duration_s: float) -> dict:
    """``hil study montecarlo``'s path (the batch engine): ``draws`` cars of ``duration_s`` on the local process
    pool (CPU count), from the pool's start to the last car's figures."""
    jobs = montecarlo_jobs(cfg, config_path, BATCH_SCENARIO, duration_s, draws, seed=1)
    start = time.perf_counter()
    records, workers = montecarlo_draws(jobs, BATCH_ENGINE, None, progress=False)
    wall_s = time.perf_counter() - start
    return {"scenario": BATCH_SCENARIO, "engine": BATCH_ENGINE, "draws": draws, "sim_s_each": duration_s,
            "workers": workers, "engines_used": dict(Counter(r["engine_used"] for r in records)),
            "wall_s": wall_s, "vehicle_s_per_s": draws * duration_s / wall_s}


def bench_montecarlo(config_path: str | None, work_dir: str) -> float:
    """``hil study montecarlo --draws 1000 --duration 20 --actuator-spread``, a fresh process, start to exit (s)."""
    cmd = [sys.executable, "-m", "hil.cli", "study", "montecarlo", "--draws", "1000", "--duration", "20",
           "--actuator-spread", "--out", os.path.join(work_dir, "montecarlo")] + (
        ["--config", config_path] if config_path else [])
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=3600)
    return time.perf_counter() - start


def bench_start_to_exit(config_path: str | None, repeats: int, work_dir: str) -> dict:
    """``hil run --lockstep --duration 1``, a fresh process each time, from its start to its exit (s)."""
    cmd = [sys.executable, "-m", "hil.cli", "run", "--lockstep", "--duration", "1",
           "--out", os.path.join(work_dir, "start-to-exit")] + (["--config", config_path] if config_path else [])
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120)
        walls.append(time.perf_counter() - start)
    return _stats(walls)


def bench_components(cfg, calls: int, repeats: int) -> dict:
    scenario = load_scenario(LOCKSTEP_SCENARIO)
    codec = Codec.from_dbc()
    out = {}
    with can.Bus(interface="virtual", channel="bench-plant") as plant_bus, \
            can.Bus(interface="virtual", channel="bench-plant") as tcu_bus:
        plant_node = build_plant_node(cfg, scenario, plant_bus, codec)
        plant = plant_node.plant
        out["plant_step_1ms_us"] = _per_call_us(plant.step, calls, repeats)
        stepper = ActuatorStepper(plant.params.actuator, cfg.plant.step_s)
        stepper.reset(65.0)
        t = [0.0]

        def actuator_step():
            t[0] += cfg.plant.step_s
            stepper.step(t[0], 65.0)

        out["actuator_step_1ms_us"] = _per_call_us(actuator_step, calls, repeats)
        tcu = build_tcu_node(cfg, scenario, tcu_bus, codec, SignalStore())  # rows kept, as in a study's run
        n_cycles, per_cycle, k = max(10, calls // 10), [], 0
        for _ in range(repeats):
            total = 0.0
            for _ in range(n_cycles):  # the plant's three frames of the period wait on the bus, as in a cycle
                plant_node.publish(k * cfg.tcu.cycle_s)
                start = time.perf_counter()
                tcu.cycle(k * cfg.tcu.cycle_s)
                total += time.perf_counter() - start
                k += 1
                while plant_bus.recv(timeout=0.0) is not None:  # the TCU's own frames
                    pass
            per_cycle.append(total / n_cycles * 1e6)
        out["tcu_cycle_us"] = _stats(per_cycle)
    sender, receiver = codec.sender("PT_Speeds"), codec.receiver(["PT_Speeds"])
    values = {"SlipSpeed": 80.0, "EngineSpeed": 2200.0, "TurbineSpeed": 2120.0}
    out["frame_encode_check_decode_us"] = _per_call_us(lambda: receiver.decode(sender.build(values)), calls, repeats)
    return out


def run_bench(cfg, quick: bool, config_path: str | None = None) -> dict:
    duration_s, repeats, calls = (5.0, 3, 500) if quick else (30.0, 5, 2000)
    # enough cars that the pool's start and the set-up per chunk are not the figure (a car of 10 s takes ~12 ms
    # on the compiled path: 64 of them, the count before it, were half set-up)
    draws, draw_s, rt_s = (16, 2.0, 3.0) if quick else (400, 10.0, 20.0)
    with tempfile.TemporaryDirectory(prefix="hil-bench-") as work_dir:
        lockstep = bench_lockstep(cfg, duration_s, repeats, work_dir)
        components = bench_components(cfg, calls, repeats)
        batch = bench_batch(cfg, config_path, draws, draw_s)
        # issue 12's Monte Carlo target, as hil study montecarlo runs it (1,000 cars of 20 s with actuator spread)
        montecarlo = None if quick else bench_montecarlo(config_path, work_dir)
        start_to_exit = bench_start_to_exit(config_path, repeats, work_dir)
        realtime = floor_and_realtime(rt_s, os.path.join(work_dir, "realtime"), config_path)
    rt, floor = realtime["realtime"], realtime["floor"]
    return {
        "lockstep_speed_x": lockstep["realtime_factor"]["median"],
        "batch_vehicle_s_per_s": batch["vehicle_s_per_s"],
        "rt_period_dev_us": rt["period_dev_us"],
        "floor_period_dev_us": floor["period_dev_us"],
        "rt_to_floor_p99_ratio": realtime["rt_to_floor_p99_ratio"],
        "rt_deadline_miss_ratio": rt["deadline_miss_ratio"],
        "tcu_compute_us": rt["tcu_compute_us"],
        "plant_compute_us": rt["plant_compute_us"],
        "startup_to_first_frame_s": rt["startup_to_first_frame_s"],
        "lockstep_start_to_exit_s": start_to_exit,
        "montecarlo_1000x20s_wall_s": montecarlo,  # None with --quick
        "quick": quick,
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "cpus": os.cpu_count()},
        "lockstep": lockstep,
        "components": components,
        "batch": batch,
        "realtime": rt,
        "floor": floor,
        "budget_note": "one 10 ms cycle holds 10 plant steps and one TCU cycle; the lockstep real-time factor "
                       "is 10 ms over their sum (plus the bus)",
    }


def headline(result: dict, key: str):
    """A headline figure by its dotted key (``rt_period_dev_us.p99``)."""
    value = result
    for part in key.split("."):
        value = value[part]
    return value


def run_bench_cmd(args) -> int:
    require("can_remote", "hil bench (its real-time run over --bus remote)")  # before minutes of measuring
    cfg = load_bench_config(args.config)
    result = run_bench(cfg, args.quick, args.config)
    lk, comp, batch, rt = result["lockstep"], result["components"], result["batch"], result["realtime"]
    print(f"lockstep {lk['scenario']} {lk['sim_s']:g} s, logging on: wall median {lk['wall_s']['median']:.2f} s "
          f"(x{lk['realtime_factor']['median']:.1f} real time, {lk['wall_s']['n']} runs)")
    for key in ("plant_step_1ms_us", "actuator_step_1ms_us", "tcu_cycle_us", "frame_encode_check_decode_us"):
        s = comp[key]
        print(f"  {key:<30} median {s['median']:8.1f} us  (min {s['min']:.1f}, max {s['max']:.1f})")
    print(f"batch ({batch['scenario']}, {batch['draws']} x {batch['sim_s_each']:g} s, {batch['workers']} workers): "
          f"{batch['vehicle_s_per_s']:.1f} vehicle-s per wall-s")
    print(f"hil run --lockstep --duration 1: start to exit median {result['lockstep_start_to_exit_s']['median']:.2f} s")
    if result["montecarlo_1000x20s_wall_s"] is not None:
        print(f"hil study montecarlo --draws 1000 --duration 20 --actuator-spread: "
              f"{result['montecarlo_1000x20s_wall_s']:.1f} s start to exit")
    print(f"real time over {rt['bus']}, {rt['duration_s']:g} s: |period deviation| p99 "
          f"{result['rt_period_dev_us']['p99']:.0f} us vs the bare loop's {result['floor_period_dev_us']['p99']:.0f} us "
          f"(x{result['rt_to_floor_p99_ratio']:.2f}), deadline misses {rt['deadline_misses']} of "
          f"{rt['cycles'] + rt['deadline_misses']}; compute p99 TCU {result['tcu_compute_us']['p99']:.0f} us, "
          f"plant {result['plant_compute_us']['p99']:.0f} us; start-up to the first frame "
          f"{result['startup_to_first_frame_s']:.2f} s")
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        recorder.write_json(args.json, result)
        print(f"written {args.json}")
    return 0


def add_arguments(p) -> None:
    p.add_argument("--quick", action="store_true", help="fewer, shorter repeats, no 1,000-car Monte Carlo (~25 s "
                                                        "instead of ~90 s here)")
    p.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    p.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    p.set_defaults(func=run_bench_cmd)
