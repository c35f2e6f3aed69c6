"""``hil tcu``: the TCU node alone in real time, e.g. against a real plant or rig on can0.

This process imports neither ``plant_sim`` nor ``tcu_design``, and of scipy only what numba's BLAS probe loads with
the TCU's kernels (a test checks its real import set against a bare numba process's).
Like a production TCU flashed with its calibration, it never runs the observer design: it reads its observer
and Kalman designs from a design file, ``--observer-design FILE`` or else the config's ``observer.design_file``.
Without one it stops before opening the bus, in one line naming ``hil design-observer`` (which writes the
file). ``hil run`` in real time designs in its own process and passes this process the file.
"""
from __future__ import annotations

from hil.commands.common import (
    EXIT_OK,
    UsageError,
    add_bus_options,
    add_common,
    add_log_format_option,
    bus_config_from_args,
    default_out_dir,
    load_run_inputs,
    log_formats_from_args,
    removed_if_refused,
)
from hil.core.recorder import DEFAULT_LOG_FORMATS
from hil.core.tcu_config import load_tcu_config
from hil.engines.realtime_tcu import run_tcu_realtime


def cmd_tcu(args) -> int:
    cfg, scenario = load_run_inputs(args, load_tcu_config)
    if not (args.observer_design or cfg.observer.design_file):
        raise UsageError("hil tcu needs an observer design file: write one with 'hil design-observer --out DIR' "
                         "and give --observer-design DIR/observer.yaml (or set observer.design_file)")
    bus_cfg = bus_config_from_args(args, cfg.bus)
    log_formats = log_formats_from_args(args) or DEFAULT_LOG_FORMATS
    out = args.out or default_out_dir()
    with removed_if_refused(out):  # a start refused on bad input leaves no run directory behind
        result = run_tcu_realtime(cfg, scenario, bus_cfg, scenario.duration_s, out, args.observer_design,
                                  log_formats=log_formats)
    print(f"tcu: {result['cycles']} cycles, {result['tx']} frames sent, results in {out}/")
    return EXIT_OK


def add_arguments(p) -> None:
    add_common(p)
    p.add_argument("--observer-design", help="observer design file written by 'hil design-observer' (needed unless "
                                             "the config's observer.design_file names one)")
    add_log_format_option(p)
    add_bus_options(p)
    p.set_defaults(func=cmd_tcu)
