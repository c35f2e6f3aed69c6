"""``hil replay LOG --out DIR [--config FILE] [--channel CH]``: the TCU's estimators on a recorded CAN log."""
from __future__ import annotations

from hil.commands.common import print_summary
from hil.core.config import load_bench_config
from hil.engines.replay import run_replay


def run_replay_cmd(args) -> int:
    cfg = load_bench_config(args.config)
    summary = run_replay(cfg, args.log, args.out, args.channel)
    print_summary(summary, args.out)
    vs = summary["replay"]["vs_log"]
    print(f"replayed {summary['cycles']} cycles of {args.log}; against the recorded estimates (max |diff|, bar): "
          + ", ".join(f"{k.replace('_max_abs_diff_bar', '')} {v:.4f}" for k, v in vs.items()
                      if k != "cycles_compared" and v is not None))
    return 0


def add_arguments(p) -> None:
    p.add_argument("log", help="CAN log (.blf, .asc, .log, .csv, .trc, .mf4: any python-can reader)")
    p.add_argument("--out", required=True, help="run directory to write")
    p.add_argument("--config", help="bench config (e.g. another observer design to try on the recording)")
    p.add_argument("--channel", help="replay only this channel of a multi-channel log")
    p.set_defaults(func=run_replay_cmd)
