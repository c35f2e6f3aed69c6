"""``hil plant``: the plant node alone in real time (same bus flags), e.g. against a real TCU."""
from __future__ import annotations

from hil.commands.common import (
    EXIT_OK,
    UsageError,
    add_bus_options,
    add_common,
    add_log_format_option,
    bus_config_from_args,
    load_run_inputs,
    log_formats_from_args,
)
from hil.core.config import load_bench_config
from hil.engines.realtime_plant import run_plant_realtime


def cmd_plant(args) -> int:
    cfg, scenario = load_run_inputs(args, load_bench_config)
    bus_cfg = bus_config_from_args(args, cfg.bus)
    log_formats = log_formats_from_args(args)
    if log_formats and not args.out:
        raise UsageError("--log-format: the plant writes its CAN logs into --out DIR; give one")
    result = run_plant_realtime(cfg, scenario, bus_cfg, args.duration or 1e9, args.out or "",
                                wait_for_tcu=not args.no_wait, log_formats=log_formats)
    print(f"plant: {result['ticks']} ticks, {result['tx']} frames sent")
    return EXIT_OK


def add_arguments(p) -> None:
    add_common(p)
    add_log_format_option(p, default=None, default_text="none: the plant writes no CAN log, as in 'hil run', "
                                                        "where the TCU's are the run's")
    add_bus_options(p)
    p.add_argument("--no-wait", action="store_true", help="start simulating at once, not at the first command")
    p.set_defaults(func=cmd_plant)
