"""``hil test-scenarios [--scenarios NAME ...] [--junit FILE] [--out DIR]``: scenarios as test cases.

Exit 0 if all pass, 1 if any check fails or a run breaks, 2 on bad input.
"""
from __future__ import annotations

import os

from hil.commands.common import default_out_dir
from hil.core.config import load_bench_config
from hil.studies.scenario_tests import all_scenario_names, junit_xml, run_scenario_tests


def run_test_scenarios_cmd(args) -> int:
    cfg = load_bench_config(args.config)
    names = args.scenarios or all_scenario_names()
    out = args.out or default_out_dir() + "-scenarios"
    results = run_scenario_tests(cfg, names, out)
    for r in results:
        status = "ERROR" if r.get("error") else ("FAIL" if r["failures"] else "pass")
        print(f"{status}  {r['scenario']:<22} {len(r['passed'])} of {len(r['passed']) + len(r['failures'])} "
              f"checks passed  ({r['time_s']:.1f} s)")
        for message in r["failures"] + ([r["error"]] if r.get("error") else []):
            print(f"      {message}")
    if args.junit:
        os.makedirs(os.path.dirname(os.path.abspath(args.junit)), exist_ok=True)
        junit_xml(results).write(args.junit, encoding="utf-8", xml_declaration=True)
        print(f"JUnit report: {args.junit}")
    failed = sum(1 for r in results if r["failures"] or r.get("error"))
    print(f"{len(results) - failed} of {len(results)} scenarios passed; run directories in {out}/")
    return 1 if failed else 0


def add_arguments(p) -> None:
    p.add_argument("--scenarios", nargs="+", metavar="NAME", help="scenario names or files (default: all)")
    p.add_argument("--junit", metavar="FILE", help="write a JUnit XML report")
    p.add_argument("--out", help="directory for the run directories (default runs/<timestamp>-scenarios)")
    p.add_argument("--config", help="bench configuration YAML (default configs/default.yaml)")
    p.set_defaults(func=run_test_scenarios_cmd)
