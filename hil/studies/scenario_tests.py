"""Every scenario as a test case: run in lockstep (deterministic), evaluate its checks, report as JUnit XML.

The JUnit XML (one ``testcase`` per scenario, a ``failure`` per failed check, an ``error`` for a run that
broke) is the schema Jenkins, GitLab and test-management tools read.
"""
from __future__ import annotations

import os
import time
import xml.etree.ElementTree as ET

from hil.core.checks import bench_checks, evaluate
from hil.core.config import SCENARIO_DIR, ConfigError
from hil.core.faults import check_faults
from hil.core.plant_assembly import scenario_plant_params
from hil.core.progress import Progress
from hil.core.scenario import load_scenario
from hil.engines.lockstep import run_lockstep
from tcc_can.codec import Codec


def _xml_text(text: str) -> str:
    """``text`` without the control characters XML 1.0 cannot hold (ElementTree would write them as is)."""
    return "".join(ch if ch in "\t\n\r" or ord(ch) >= 0x20 else "?" for ch in str(text))


def junit_xml(results: list[dict], suite_name: str = "hil test-scenarios") -> ET.ElementTree:
    """JUnit XML (the schema Jenkins / GitLab read): one testcase per scenario, a failure per failed check."""
    failures = sum(1 for r in results if r["failures"])
    errors = sum(1 for r in results if r.get("error"))
    total_s = sum(r["time_s"] for r in results)
    suites = ET.Element("testsuites", tests=str(len(results)), failures=str(failures), errors=str(errors),
                        time=f"{total_s:.3f}")
    suite = ET.SubElement(suites, "testsuite", name=suite_name, tests=str(len(results)), failures=str(failures),
                          errors=str(errors), time=f"{total_s:.3f}")
    for r in results:
        case = ET.SubElement(suite, "testcase", classname="scenarios", name=_xml_text(r["scenario"]),
                             time=f"{r['time_s']:.3f}")
        if r.get("error"):
            ET.SubElement(case, "error", message=_xml_text(r["error"])).text = _xml_text(r["error"])
        for message in r["failures"]:
            ET.SubElement(case, "failure", message=_xml_text(message)).text = _xml_text(message)
        if r.get("run_dir"):
            ET.SubElement(case, "system-out").text = (f"run directory: {r['run_dir']}\n"
                                                      + "\n".join(f"pass: {c}" for c in r["passed"]))
    ET.indent(suites)
    return ET.ElementTree(suites)


def run_scenario_tests(cfg, names: list[str], out_dir: str, quiet: bool = False) -> list[dict]:
    """Run each scenario in lockstep and check it; one result dict per scenario. Progress (weighted by the
    scenarios' simulated seconds) on stderr unless ``quiet``."""
    scenarios = [load_scenario(n) for n in names]  # every file, variation and fault checks out before any run
    codec = Codec.from_dbc()
    seen: dict[str, str] = {}
    for scenario in scenarios:
        if scenario.name in seen:
            raise ConfigError(f"{scenario.source}: name {scenario.name!r} is also {seen[scenario.name]}'s: "
                              "each scenario needs its own run directory")
        seen[scenario.name] = scenario.source
        scenario_plant_params(cfg, scenario)
        check_faults(scenario, codec)
    results = []
    progress = Progress(int(round(sum(s.duration_s for s in scenarios))), "test-scenarios (simulated s)",
                        quiet=quiet, delay_s=2.0)
    for scenario in scenarios:
        run_dir = os.path.join(out_dir, scenario.name)
        start = time.perf_counter()
        try:
            summary = run_lockstep(cfg, scenario, run_dir).summary
        except Exception as exc:  # a run that broke is a test error, the others still run and report
            results.append({"scenario": scenario.name, "failures": [], "passed": [], "run_dir": run_dir,
                            "error": f"{type(exc).__name__}: {exc}", "time_s": time.perf_counter() - start})
            progress.advance(int(round(scenario.duration_s)))
            continue
        outcomes = bench_checks(summary, scenario) + [(c.describe(), evaluate(c, summary)) for c in scenario.checks]
        failures = [message for _, message in outcomes if message]
        passed = [name for name, message in outcomes if not message]
        results.append({"scenario": scenario.name, "failures": failures, "passed": passed, "run_dir": run_dir,
                        "time_s": time.perf_counter() - start})
        progress.advance(int(round(scenario.duration_s)))
    progress.close()
    return results


def all_scenario_names() -> list[str]:
    return sorted(f[:-5] for f in os.listdir(SCENARIO_DIR) if f.endswith(".yaml"))
