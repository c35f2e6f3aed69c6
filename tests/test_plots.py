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

