"""``hil study paper | montecarlo | tradeoff | diagnosis``: batch studies in lockstep."""
from __future__ import annotations

from hil.engines.batch import BATCH_ENGINE, ENGINES
from hil.studies.diagnosis import FAULT_PROFILES, FAULT_VARIATIONS, HEALTHY_SCENARIOS, run_diagnosis
from hil.studies.paper import PAPER_SCENARIOS, run_montecarlo, run_paper, run_tradeoff


def add_arguments(p) -> None:
    sub = p.add_subparsers(dest="study", required=True, parser_class=type(p))
    q = sub.add_parser("paper", help="run the paper's scenarios in lockstep -> study.json")
    q.add_argument("--out", required=True, help="directory for study.json, study.png and the scenarios' run directories")
    q.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    q.add_argument("--scenarios", nargs="*", help=f"subset (default: {' '.join(PAPER_SCENARIOS)})")
    q.set_defaults(func=run_paper)
    q = sub.add_parser("montecarlo", help="parameter draws inside the design ranges -> montecarlo.json")
    q.add_argument("--out", required=True, help="directory for montecarlo.json and montecarlo.png")
    q.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    q.add_argument("--scenario", default="paper-combined", help="the scenario every draw runs (name or file)")
    q.add_argument("--draws", type=int, default=200, help="parameter draws (runs)")
    q.add_argument("--actuator-spread", action="store_true",
                   help="also draw the actuator unit (identified, unit_b, unit_c) and the oil temperature 20-120 degC")
    q.add_argument("--duration", type=float, default=10.0, help="seconds per draw")
    q.add_argument("--seed", type=int, default=1, help="seed of the draws (same seed, same draws)")
    q.add_argument("--jobs", type=int, help="worker processes (default: CPU count)")
    q.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the draws on this dask.distributed scheduler's workers (extra [dask]) instead of --jobs here")
    q.add_argument("--engine", choices=ENGINES, default=BATCH_ENGINE,
                   help="batch: the nodes on DBC-quantised signals, no frames (default; hil.engines.batch); "
                        "lockstep: each draw a full lockstep run with CAN frames")
    q.set_defaults(func=run_montecarlo)
    q = sub.add_parser("tradeoff", help="observer design sweep (p11 scale x eps) -> tradeoff.json")
    q.add_argument("--out", required=True, help="directory for tradeoff.json and tradeoff.png")
    q.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    q.add_argument("--scenarios", nargs="+", default=["paper-combined", "initial-error"], help="scenarios each design runs")
    q.add_argument("--p11-scales", nargs="+", type=float, default=[1.0, 10.0, 100.0], help="multiples of the design's p11 to sweep")
    q.add_argument("--eps", nargs="+", type=float, default=[0.5, 5.0], help="boundary layers (rad/s)")
    q.set_defaults(func=run_tradeoff)
    q = sub.add_parser("diagnosis", help="on-board actuator monitor: healthy cars vs actuator faults -> diagnosis.json")
    q.add_argument("--out", required=True, help="directory for diagnosis.json, diagnosis.png and the runs")
    q.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    q.add_argument("--healthy", nargs="*", default=list(HEALTHY_SCENARIOS), help="healthy scenarios")
    q.add_argument("--profiles", nargs="*", default=list(FAULT_PROFILES), help="scenarios the faults run on")
    q.add_argument("--faults", nargs="*", default=list(FAULT_VARIATIONS), help="fault variations (config)")
    q.add_argument("--keep-runs", action="store_true", help="write each run's directory under DIR/runs")
    q.set_defaults(func=run_diagnosis)
