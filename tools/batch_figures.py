"""Batch engine figures (issue 12): Monte Carlo throughput old vs new, and where a batch vehicle's time goes.

    python tools/batch_figures.py throughput [--draws 24] [--duration 10] [--repeats 3] [--jobs 2]
    python tools/batch_figures.py profile [--duration 20]

``throughput``: ``hil study montecarlo``'s cars (paper-combined, actuator spread) on the lockstep engine and on
the batch engine, interleaved (lockstep, batch, lockstep, batch, ...), each from the pool's start to the last
car's figures: vehicle-seconds per wall-second, median / min / max, and the load average before and after.
``profile``: one car of ``--duration`` s on the batch engine in this process, the wall time of each part per
10 ms cycle (the TCU's cycle, the plant node's tick, the plant's kernel call alone) and the top functions by
own time under cProfile (whose overhead inflates the Python parts: read the shares, not the µs).
"""
from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import statistics
import time

from hil.core.config import load_bench_config
from hil.core.scenario import load_scenario
from hil.engines import batch as batch_module  # its node builders, wrapped by profile() to time the parts
from hil.engines.batch import BATCH_ENGINE, LOCKSTEP_ENGINE, BatchEngine
from hil.studies.paper import draw_scenario, montecarlo_draws, montecarlo_jobs

SCENARIO = "paper-combined"


def throughput(args) -> None:
    cfg = load_bench_config(None)
    jobs = montecarlo_jobs(cfg, None, SCENARIO, args.duration, args.draws, seed=1, actuator_spread=True)
    load_before = os.getloadavg()
    rates: dict[str, list[float]] = {LOCKSTEP_ENGINE: [], BATCH_ENGINE: []}
    results = {}
    for _ in range(args.repeats):
        for engine in (LOCKSTEP_ENGINE, BATCH_ENGINE):
            start = time.perf_counter()
            results[engine], workers = montecarlo_draws(jobs, engine, args.jobs, progress=False)
            rates[engine].append(args.draws * args.duration / (time.perf_counter() - start))
    same = results[LOCKSTEP_ENGINE] == results[BATCH_ENGINE]
    print(f"{args.draws} cars x {args.duration:g} s ({SCENARIO}, actuator spread), {workers} workers, "
          f"{args.repeats} interleaved repeats; load average before {load_before[0]:.1f}, after "
          f"{os.getloadavg()[0]:.1f}; per-car figures identical on both engines: {same}")
    for engine, values in rates.items():
        print(f"  {engine:<9} vehicle-s per wall-s: median {statistics.median(values):7.1f}  "
              f"(min {min(values):.1f}, max {max(values):.1f})")
    print(f"  ratio of the medians: {statistics.median(rates[BATCH_ENGINE]) / statistics.median(rates[LOCKSTEP_ENGINE]):.1f}x")


def profile(args) -> None:
    cfg = load_bench_config(None)
    job = montecarlo_jobs(cfg, None, SCENARIO, args.duration, 1, seed=1, actuator_spread=True)[0]
    scenario = draw_scenario(load_scenario(SCENARIO), job[3], args.duration)
    engine = BatchEngine()
    engine.run(cfg, scenario)  # warm: kernels, model files, designs
    walls = []
    for _ in range(3):
        start = time.perf_counter()
        engine.run(cfg, scenario)
        walls.append(time.perf_counter() - start)
    cycles = int(round(args.duration / cfg.tcu.cycle_s))
    wall = statistics.median(walls)
    print(f"one car, {args.duration:g} s ({cycles} cycles): median {wall:.3f} s = {wall / cycles * 1e6:.1f} us per cycle, "
          f"{args.duration / wall:.0f} vehicle-s per wall-s on one core (load average {os.getloadavg()[0]:.1f})")
    # the parts, timed inside the engine's own loop: wrap the two calls it makes per cycle
    parts = {"tcu.cycle": 0.0, "plant_node.tick": 0.0, "plant kernel (Plant.advance)": 0.0}

    def timed(name, fn):
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            out = fn(*a, **k)
            parts[name] += time.perf_counter() - t0
            return out
        return wrapper

    build_plant, build_tcu = batch_module.build_plant_node, batch_module.tcu_assembly.build_tcu_node

    def plant_node(*a, **k):
        node = build_plant(*a, **k)
        node.tick = timed("plant_node.tick", node.tick)
        node.plant.advance = timed("plant kernel (Plant.advance)", node.plant.advance)
        return node

    def tcu_node(*a, **k):
        node = build_tcu(*a, **k)
        node.cycle = timed("tcu.cycle", node.cycle)
        return node

    batch_module.build_plant_node = plant_node
    batch_module.tcu_assembly.build_tcu_node = tcu_node
    try:
        start = time.perf_counter()
        engine.run(cfg, scenario)
        total = time.perf_counter() - start
    finally:
        batch_module.build_plant_node, batch_module.tcu_assembly.build_tcu_node = build_plant, build_tcu
    print(f"parts per cycle (instrumented run, {total / cycles * 1e6:.1f} us per cycle in all):")
    for name, seconds in parts.items():
        print(f"  {name:<30} {seconds / cycles * 1e6:6.1f} us  ({seconds / total:5.1%})")
    rest = total - parts["tcu.cycle"] - parts["plant_node.tick"]
    print(f"  {'engine loop, summary, set-up':<30} {rest / cycles * 1e6:6.1f} us  ({rest / total:5.1%})")
    prof = cProfile.Profile()
    prof.enable()
    engine.run(cfg, scenario)
    prof.disable()
    text = io.StringIO()
    pstats.Stats(prof, stream=text).sort_stats("tottime").print_stats(18)
    print("cProfile, own time (inflated by the profiler):")
    print("\n".join(line for line in text.getvalue().splitlines() if line.strip())[-2600:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    t = sub.add_parser("throughput")
    t.add_argument("--draws", type=int, default=24)
    t.add_argument("--duration", type=float, default=10.0)
    t.add_argument("--repeats", type=int, default=3)
    t.add_argument("--jobs", type=int, default=2)
    t.set_defaults(func=throughput)
    p = sub.add_parser("profile")
    p.add_argument("--duration", type=float, default=20.0)
    p.set_defaults(func=profile)
    args = parser.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
