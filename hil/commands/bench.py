"""``hil bench [--quick] --json FILE``: how fast the bench runs on this machine (medians of repeats).

Measures, each repeated and reported as median (and min / max): a lockstep run of the ``slip-steps``
scenario (wall time, real-time factor = simulated / wall seconds), and the parts of one 10 ms cycle — the
plant's 1 ms step (its 9-state actuator alone too), the TCU's cycle (CAN in, E2E supervision, controller,
predictor and three observers, CAN out; with the plant's frames waiting on a python-can ``virtual`` bus) and
one frame's E2E encode + check + decode. Wall-clock figures depend on the machine and its load: compare
ratios and medians on one machine, never absolute times across machines (the tests do not assert them).
"""
from __future__ import annotations

import dataclasses
import os
import platform
import statistics
import time

import can

from hil.core import recorder
from hil.core.config import load_bench_config
from hil.core.plant_assembly import build_plant_node
from hil.core.scenario import load_scenario
from hil.core.signal_log import SignalStore
from hil.core.tcu_assembly_with_design import build_tcu_node
from hil.engines.lockstep import run_lockstep
from plant_sim.actuator_stepper import ActuatorStepper
from tcc_can.codec import Codec

LOCKSTEP_SCENARIO = "slip-steps"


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


def bench_lockstep(cfg, duration_s: float, repeats: int) -> dict:
    scenario = dataclasses.replace(load_scenario(LOCKSTEP_SCENARIO), duration_s=duration_s)
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        run_lockstep(cfg, scenario, None)
        walls.append(time.perf_counter() - start)
    wall = _stats(walls)
    return {"scenario": LOCKSTEP_SCENARIO, "sim_s": duration_s, "wall_s": wall,
            "realtime_factor": {"median": duration_s / wall["median"], "min": duration_s / wall["max"],
                                "max": duration_s / wall["min"]}}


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


def run_bench(cfg, quick: bool) -> dict:
    duration_s, repeats, calls = (5.0, 3, 500) if quick else (30.0, 5, 2000)
    return {
        "quick": quick,
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "cpus": os.cpu_count()},
        "lockstep": bench_lockstep(cfg, duration_s, repeats),
        "components": bench_components(cfg, calls, repeats),
        "budget_note": "one 10 ms cycle holds 10 plant steps and one TCU cycle; the lockstep real-time factor "
                       "is 10 ms over their sum (plus the bus)",
    }


def run_bench_cmd(args) -> int:
    cfg = load_bench_config(args.config)
    result = run_bench(cfg, args.quick)
    lk, comp = result["lockstep"], result["components"]
    print(f"lockstep {lk['scenario']} {lk['sim_s']:g} s: wall median {lk['wall_s']['median']:.2f} s "
          f"(x{lk['realtime_factor']['median']:.1f} real time, {lk['wall_s']['n']} runs)")
    for key in ("plant_step_1ms_us", "actuator_step_1ms_us", "tcu_cycle_us", "frame_encode_check_decode_us"):
        s = comp[key]
        print(f"  {key:<30} median {s['median']:8.1f} us  (min {s['min']:.1f}, max {s['max']:.1f})")
    if args.json:
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        recorder.write_json(args.json, result)
        print(f"written {args.json}")
    return 0


def add_subparser(subparsers) -> None:
    p = subparsers.add_parser("bench", help="how fast the bench runs here: lockstep factor, per-part costs")
    p.add_argument("--quick", action="store_true", help="fewer, shorter repeats (~3 s instead of ~15 s here)")
    p.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    p.add_argument("--config")
    p.set_defaults(func=run_bench_cmd)
