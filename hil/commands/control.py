"""``hil control``: override the running bench's target slip, throttle, grade or gear over CAN (BENCH_Control).

Joins the bench's bus like any client (``-i remote -c ws://127.0.0.1:PORT`` as ``hil run --bus remote``
prints it, ``--bus vcan0``, or any python-can interface), sends one ``BENCH_Control`` state (three identical
frames, 10 ms apart) and leaves. The state holds until the next: each call states the whole override set
(``hil control --target-slip 90 --throttle 40``); ``--release`` gives every input back to the scenario.
"""
from __future__ import annotations

from hil.commands.common import EXIT_OK, UsageError, add_bus_options, bus_config_from_args
from hil.core.bench_control import checked_request, send_control
from hil.core.bus import check_remote_server, open_bus
from hil.core.config_loader import ConfigError
from hil.core.tcu_config import load_tcu_config
from tcc_can.codec import Codec

FLAGS = {"target_slip_rpm": "--target-slip", "throttle_pct": "--throttle", "grade_pct": "--grade", "gear": "--gear",
         "release": "--release"}  # the request's keys as this command's flags


def cmd_control(args) -> int:
    values = {"target_slip_rpm": args.target_slip, "throttle_pct": args.throttle, "grade_pct": args.grade,
              "gear": args.gear, "release": args.release}
    try:
        request = checked_request(values, "hil control", names=FLAGS)  # errors name the flags
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    bus_cfg = bus_config_from_args(args, load_tcu_config(args.config).bus)
    if bus_cfg.interface == "virtual":
        raise UsageError("python-can 'virtual' is in-process only: name the running bench's bus "
                         "(-i remote -c ws://127.0.0.1:PORT, --bus vcan0, or -i/-c/-b)")
    if bus_cfg.interface == "remote":
        check_remote_server(bus_cfg)
    bus = open_bus(bus_cfg)
    try:
        sent = send_control(bus, Codec.from_dbc(), request)
    finally:
        bus.shutdown()
    overridden = ", ".join(f"{k} {v:g}" for k, v in values.items() if k != "release" and v is not None)
    print(f"control: {'released every override' if request.release else overridden} "
          f"({sent} BENCH_Control frames on {bus_cfg.interface}:{bus_cfg.remote_url if bus_cfg.interface == 'remote' else bus_cfg.channel})")
    return EXIT_OK


def add_arguments(p) -> None:
    p.add_argument("--target-slip", type=float, metavar="RPM", help="target slip, rpm (-500..3000; the TCU's)")
    p.add_argument("--throttle", type=float, metavar="PCT", help="throttle, %% (0..100; the plant's driver)")
    p.add_argument("--grade", type=float, metavar="PCT", help="road grade, %% (-40..40)")
    p.add_argument("--gear", type=int, metavar="N", help="gear 1..4")
    p.add_argument("--release", action="store_true", help="give every input back to the scenario's profile")
    p.add_argument("--config", help="bench configuration YAML (its bus section; default configs/default.yaml)")
    add_bus_options(p)
    p.set_defaults(func=cmd_control)
