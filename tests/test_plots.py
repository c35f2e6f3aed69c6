"""The plots of the studies, the batch and the identification (issue 13): each command writes its PNG, and the
arrays it draws (captured from the command's own call) are the figures of the JSON it wrote beside it.

A spy wraps each command's plot function: it keeps the data the command drew and still draws them, so the
test checks both the file and the numbers in it. Short runs (3-6 s of simulated time) keep the module under
a minute on two cores.
"""
import json

import numpy as np
import pytest
import yaml
from scipy import signal

from hil.cli import main
from hil.core import metrics
from hil.core.batch_plot import DEFAULT_HEADLINE
from hil.core.identification_plot import residual_mse_bar2
from tcu_design.identification import multisine

pytest.importorskip("matplotlib")  # the [plot] extra: without it the commands print a note (test_packaging)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _spy(monkeypatch, module, name):
    """Replace ``module.name`` (a plot function) by a wrapper that records its first argument, then draws."""
    calls = []
    real = getattr(module, name)

    def spy(data, *args, **kwargs):
        calls.append(data)
        return real(data, *args, **kwargs)

    monkeypatch.setattr(module, name, spy)
    return calls


def _png(path, min_bytes=20_000):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > min_bytes, f"{path}: {len(data)} bytes"


def _short_scenario(tmp_path, name, duration_s, **changes):
    """A copy of a shipped scenario, ``duration_s`` long, as a file (the commands take names or files)."""
    data = yaml.safe_load(open(f"configs/scenarios/{name}.yaml", encoding="utf-8"))
    data.update(name=f"{name}-{duration_s:g}s", duration_s=duration_s, **changes)
    path = tmp_path / f"{data['name']}.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_study_png_draws_every_estimator_with_the_jsons_errors(tmp_path, monkeypatch):
    import hil.studies.paper as paper

    calls = _spy(monkeypatch, paper, "plot_study")
    scenario = _short_scenario(tmp_path, "paper-combined", 6.0)
    main(["study", "paper", "--scenarios", scenario, "--out", str(tmp_path / "out")])
    _png(tmp_path / "out" / "study.png")
    study = json.loads((tmp_path / "out" / "study.json").read_text())
    (name, panels), = calls[0].items()
    figures = study["scenarios"][name]["estimators"]
    # every estimator of the JSON is drawn, the Kalman filter and the reference predictor included
    assert set(panels.estimates_bar) == set(figures) and {"est", "kf", "pred"} <= set(figures)
    for estimator, error in panels.errors_bar.items():
        late = error[panels.window]
        assert late.size == figures[estimator]["samples"]
        assert np.sqrt(np.mean(late ** 2)) == pytest.approx(figures[estimator]["rms_bar"], rel=1e-9)
        assert np.mean(np.abs(late) <= metrics.WITHIN_BAR) == pytest.approx(figures[estimator]["within_0p1"])
    # the y ranges come from the scored window: the start transient lies outside them
    lo, hi = panels.error_ylim_bar
    every_error = np.concatenate([e[np.isfinite(e)] for e in panels.errors_bar.values()])
    assert np.abs(every_error).max() > max(-lo, hi) + 1.0  # the 1.9 bar start (before the estimates converge)
    assert hi - lo < 1.0
    scored = np.concatenate([e[panels.window] for e in panels.errors_bar.values()])
    assert np.mean((scored >= lo) & (scored <= hi)) >= 0.99
    assert panels.window_start_s == pytest.approx(float(panels.t_s[panels.window][0]))


def test_montecarlo_png_marks_the_jsons_percentiles_of_the_drawn_draws(tmp_path, monkeypatch):
    import hil.studies.paper as paper

    calls = _spy(monkeypatch, paper, "plot_montecarlo")
    main(["study", "montecarlo", "--out", str(tmp_path), "--draws", "4", "--duration", "3", "--jobs", "1",
          "--actuator-spread"])
    _png(tmp_path / "montecarlo.png")
    result = json.loads((tmp_path / "montecarlo.json").read_text())
    data = calls[0]
    assert {"rms_observer", "rms_kalman", "rms_predictor", "rms_reference"} <= set(data)
    for key, d in data.items():
        drawn = np.sort([r[key] for r in result["runs"]])
        np.testing.assert_array_equal(d.rms_bar, drawn)
        np.testing.assert_allclose(d.share, [0.25, 0.5, 0.75, 1.0])
        assert d.p50_bar == result["summary"][key]["p50"] == pytest.approx(float(np.percentile(drawn, 50)))
        assert d.p95_bar == result["summary"][key]["p95"] == pytest.approx(float(np.percentile(drawn, 95)))


def test_tradeoff_png_draws_the_jsons_grid(tmp_path, monkeypatch):
    import hil.studies.paper as paper

    calls = _spy(monkeypatch, paper, "plot_tradeoff")
    scenarios = [_short_scenario(tmp_path, "paper-combined", 3.0), _short_scenario(tmp_path, "initial-error", 3.0)]
    assert main(["study", "tradeoff", "--out", str(tmp_path), "--scenarios", *scenarios,
                 "--p11-scales", "1", "10", "--eps", "5"]) == 0
    _png(tmp_path / "tradeoff.png")
    grid = json.loads((tmp_path / "tradeoff.json").read_text())["grid"]
    lines, designs = calls[0]
    assert list(lines) == list(grid[0]["scenarios"]) == ["paper-combined-3s", "initial-error-3s"]
    for name, (line,) in lines.items():
        assert line.eps_radps == 5.0 and line.p11_scales == [1.0, 10.0]
        assert line.mse_observer_bar2 == [p["scenarios"][name]["mse_observer"] for p in grid]
        assert line.mse_luenberger_bar2 == [p["scenarios"][name]["mse_luenberger"] for p in grid]
    assert [(d.p11_scale, d.mse_observer_bar2) for d in designs] == [
        (p["p11_scale"], [p["scenarios"][n]["mse_observer"] for n in lines]) for p in grid]
    assert designs[0].mse_observer_bar2 != designs[1].mse_observer_bar2  # the design moves the figures


def test_diagnosis_png_draws_the_monitor_ratio_and_its_windows_as_the_json_says(tmp_path, monkeypatch):
    import hil.studies.diagnosis as diagnosis

    calls = _spy(monkeypatch, diagnosis, "plot_diagnosis")
    healthy = _short_scenario(tmp_path, "initial-error", 4.0)
    assert main(["study", "diagnosis", "--out", str(tmp_path), "--healthy", healthy, "--profiles", healthy,
                 "--faults", "actuator_weak_supply"]) == 0
    _png(tmp_path / "diagnosis.png")
    result = json.loads((tmp_path / "diagnosis.json").read_text())
    ok, fault = calls[0]
    records = [result["healthy"]["initial-error-4s"], result["faults"]["actuator_weak_supply@initial-error-4s"]]
    assert (ok.fault, fault.fault) == (False, True)
    for trace, record in zip((ok, fault), records):
        assert np.nanmax(trace.ratio) == pytest.approx(record["max_ratio"], rel=1e-12)
    assert not records[0]["confirmed"] and ok.confirmed_spans_s == [] and np.nanmax(ok.ratio) < 1.0
    assert records[1]["confirmed"]
    assert fault.pending_spans_s[0][0] == pytest.approx(records[1]["first_pending_s"])
    assert fault.confirmed_spans_s == [(pytest.approx(records[1]["confirmed_at_s"]),
                                        pytest.approx(float(fault.t_s[-1]) + 0.01))]
    assert "CONFIRMED at" in fault.title


def test_batch_png_has_one_bar_per_run_of_the_headline(tmp_path, monkeypatch):
    import hil.commands.batch as batch

    calls = _spy(monkeypatch, batch, "plot_batch")
    plan = tmp_path / "plan.yaml"
    plan.write_text(yaml.safe_dump({"name": "two", "scenarios": ["initial-error"], "variations": [[], ["mu_low"]],
                                    "duration_s": 3, "headline": "slip_rms_rpm"}))
    assert main(["batch", str(plan), "--out", str(tmp_path / "out"), "--jobs", "1"]) == 0
    _png(tmp_path / "out" / "batch.png")
    result = json.loads((tmp_path / "out" / "batch.json").read_text())
    data = calls[0]
    assert result["headline"] == data.headline == "slip_rms_rpm" and data.unit == "rpm"
    assert data.runs == ["initial-error", "initial-error__mu_low"]
    assert data.values == [r["slip_rms_rpm"] for r in result["runs"]] and data.failed == [False, False]
    assert data.rms_bar["est"] == [r["estimators"]["est"]["rms_bar"] for r in result["runs"]]


def test_batch_headline_defaults_and_an_unknown_one_is_named(tmp_path, capsys):
    import hil.commands.batch as batch

    plan = tmp_path / "plan.yaml"
    plan.write_text(yaml.safe_dump({"scenarios": ["initial-error"]}))
    assert batch.load_plan(str(plan))["headline"] == DEFAULT_HEADLINE
    plan.write_text(yaml.safe_dump({"scenarios": ["initial-error"], "headline": "happiness"}))
    assert main(["batch", str(plan), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "headline" in err and "happiness" in err
    assert not (tmp_path / "out").exists()


def test_identification_png_gain_phase_and_residuals_of_a_known_actuator(tmp_path, monkeypatch):
    """Offline fit of a known 5 Hz, zeta 0.6, 0.1 bar/% system (ZOH): the drawn reduced model's |G| and phase
    are the true system's (scipy's freqz of it), the drawn residuals' mean squares are model.yaml's."""
    import hil.commands.identify as identify

    calls = _spy(monkeypatch, identify, "plot_identification")
    dt = 0.01
    wn, zeta = 2 * np.pi * 5.0, 0.6
    num, den, _ = signal.cont2discrete(([0.1 * wn**2], [1, 2 * zeta * wn, wn**2]), dt, method="zoh")
    u = np.concatenate([multisine(seed=3, amplitude_pct=20.0), multisine(seed=4, amplitude_pct=20.0)])
    rng = np.random.default_rng(5)
    p = signal.lfilter(np.ravel(num), den, u - 60.0) + rng.normal(0.0, 0.01, u.size)
    csv = tmp_path / "bench.csv"
    with open(csv, "w") as fh:
        fh.write("t_s,duty_pct,pressure_bar\n")
        fh.writelines(f"{k * dt:.6f},{a:.6f},{b:.6f}\n" for k, (a, b) in enumerate(zip(u, p)))
    assert main(["identify", "--from-csv", str(csv), "--out", str(tmp_path / "id")]) == 0
    _png(tmp_path / "id" / "identification.png")
    model = yaml.safe_load((tmp_path / "id" / "model.yaml").read_text())
    data = calls[0]
    for key in ("arx10", "reduced", "hammerstein"):
        assert residual_mse_bar2(data.residual_bar[key]) == pytest.approx(
            model["metrics"]["validation"][f"mse_{key}"], rel=1e-9)
    _, g_true = signal.freqz(np.ravel(num), den, worN=data.freqs_hz, fs=1.0 / dt)
    band = data.freqs_hz <= 10.0
    np.testing.assert_allclose(data.gain_bar_per_pct["reduced"][band], np.abs(g_true)[band], rtol=0.03)
    np.testing.assert_allclose(data.phase_deg["reduced"][band], np.degrees(np.unwrap(np.angle(g_true)))[band],
                               atol=2.0)
    assert data.gain_bar_per_pct["reduced"][0] == pytest.approx(0.1, rel=0.02)  # the static gain, bar/%
    assert np.interp(5.0, data.freqs_hz, data.phase_deg["reduced"]) == pytest.approx(-99.0, abs=3.0)

