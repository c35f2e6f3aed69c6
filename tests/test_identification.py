"""Identification numerics (paper Sec. 3): excitation, ARX, reduction, Hammerstein, Tustin, model file."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
import yaml

from tcu_design import identification as idf
from tcu_design.identification import fits
from tcu_emulator.actuator_model import IdentifiedActuator, Predictor, load_actuator_model

DT = 0.01
U_OFF = 60.0


def zoh(num, den):
    b, a, _ = scipy.signal.cont2discrete((num, den), DT, method="zoh")
    return np.ravel(b), np.asarray(a)


def second_order(f_hz=5.0, zeta=0.6, gain=0.1):
    """ZOH discretisation of gain * wn^2 / (s^2 + 2 zeta wn s + wn^2): bar per % duty."""
    wn = 2 * math.pi * f_hz
    return zoh([gain * wn**2], [1.0, 2 * zeta * wn, wn**2])


B5, A5 = second_order()


def phi_true(u):
    return 1.0 + 0.03 * (u - U_OFF) + 0.002 * (u - U_OFF) ** 2


def hammerstein_plant(u):
    return scipy.signal.lfilter(B5, A5, phi_true(u) * (u - U_OFF))


def linear_plant(u):
    return scipy.signal.lfilter(B5, A5, u - U_OFF)


U_FIT = idf.multisine(seed=1, amplitude_pct=20.0)
U_VAL = idf.multisine(seed=2, amplitude_pct=20.0)


@pytest.fixture(scope="module")
def noisy_result():
    rng = np.random.default_rng(7)
    y_fit = hammerstein_plant(U_FIT) + 0.05 * rng.standard_normal(U_FIT.size)
    y_val = hammerstein_plant(U_VAL) + 0.05 * rng.standard_normal(U_VAL.size)
    return idf.identify(U_FIT, y_fit, U_VAL, y_val, DT)


# --- excitation ----------------------------------------------------------------------------------


@pytest.mark.parametrize("phases", ["random", "schroeder"])
@pytest.mark.parametrize("line_amplitudes", ["flat", "random"])
def test_multisine_has_50_lines_in_band_and_none_outside(phases, line_amplitudes):
    u = idf.multisine(seed=3, phases=phases, line_amplitudes=line_amplitudes)
    assert u.size == 1024
    spec = np.abs(np.fft.rfft(u - u.mean())) / u.size
    freqs = np.fft.rfftfreq(u.size, DT)
    lines = spec > 1e-9 * spec.max()
    assert int(lines.sum()) == 50
    assert np.all(freqs[lines] <= 10.0) and np.all(freqs[lines] > 0.0)
    assert abs(u.mean() - U_OFF) < 1e-9  # offset is exact (no DC line)
    bins = idf.multisine_bins()
    assert np.array_equal(np.flatnonzero(lines), bins)
    assert bins[0] == 1 and bins[-1] == 102  # 0.098 Hz .. 9.96 Hz


def test_multisine_peak_range_and_seed():
    u = idf.multisine(seed=5, amplitude_pct=15.0)
    assert np.max(np.abs(u - U_OFF)) == pytest.approx(15.0, abs=1e-12)
    assert np.array_equal(u, idf.multisine(seed=5, amplitude_pct=15.0))
    assert not np.allclose(u, idf.multisine(seed=6, amplitude_pct=15.0))
    clipped = idf.multisine(seed=5, amplitude_pct=30.0, duty_range_pct=(40.0, 85.0))
    assert clipped.min() == 40.0 and clipped.max() <= 85.0


def test_multisine_rejects_too_few_bins():
    with pytest.raises(ValueError, match="only 10 DFT bins"):
        idf.multisine(n_sines=50, band_hz=(0.05, 1.0))


# --- ARX -----------------------------------------------------------------------------------------


def test_fit_arx_recovers_second_order_noise_free():
    m = idf.fit_arx(U_FIT, linear_plant(U_FIT), 2, 2, U_OFF, DT)
    np.testing.assert_allclose(m.a, A5, atol=1e-6)
    np.testing.assert_allclose(m.b, B5, atol=1e-6)
    assert m.b[0] == 0.0  # Eq. 2: one-sample delay
    f, z = idf.second_order_characteristics(m.a, DT)
    assert f == pytest.approx(5.0, abs=1e-6) and z == pytest.approx(0.6, abs=1e-6)
    assert idf.prediction_mse(m, U_VAL, linear_plant(U_VAL)) < 1e-20


def test_fit_arx_noisy_equation_error_within_5_percent():
    rng = np.random.default_rng(0)
    e = 0.02 * rng.standard_normal(U_FIT.size)
    y = scipy.signal.lfilter(B5, A5, U_FIT - U_OFF) + scipy.signal.lfilter([1.0], A5, e)  # ARX noise
    m = idf.fit_arx(U_FIT, y, 2, 2, U_OFF, DT)
    f, z = idf.second_order_characteristics(m.a, DT)
    assert abs(f - 5.0) / 5.0 < 0.05  # measured: 4.99 Hz
    assert abs(z - 0.6) / 0.6 < 0.05
    assert idf.static_gain(m) == pytest.approx(0.1, rel=0.03)
    assert idf.prediction_mse(m, U_FIT, y) == pytest.approx(0.02**2, rel=0.15)


def test_arx10_noise_free_reduces_exactly():
    m10 = idf.fit_arx(U_FIT, linear_plant(U_FIT), 10, 10, U_OFF, DT)
    r = idf.reduce_arx(m10)
    np.testing.assert_allclose(r.model.a, A5, atol=1e-6)
    np.testing.assert_allclose(r.model.b, B5, atol=1e-6)
    assert r.band_singular_values[2] < 1e-6 * r.band_singular_values[0]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_arx10_noisy_reduces_to_5hz_despite_out_of_band_freedom(seed):
    rng = np.random.default_rng(seed)
    y = linear_plant(U_FIT) + 0.05 * rng.standard_normal(U_FIT.size)  # measurement noise, 0-50 Hz
    m10 = idf.fit_arx(U_FIT, y, 10, 10, U_OFF, DT)
    r = idf.reduce_arx(m10, band_hz=10.0)
    assert abs(r.natural_frequency_hz - 5.0) / 5.0 < 0.05  # measured 4.99-5.08 Hz
    assert abs(r.damping - 0.6) / 0.6 < 0.1
    assert r.in_band_max_rel_error < 0.05  # 10th vs 2nd order agree in 0-6 Hz (paper Fig. 4)
    # the unexcited band is where ordinary balanced truncation goes wrong: it keeps a spurious mode
    ordinary = idf.reduce_arx(m10, band_hz=None)
    assert ordinary.natural_frequency_hz > 20.0  # measured ~45 Hz
    assert r.hankel_singular_values[0] > 100 * r.band_singular_values[0]


# --- Gramians and balanced truncation ------------------------------------------------------------


def two_mode_system():
    """2 Hz (gain 0.1) + 30 Hz (gain 0.001) modes, both zeta 0.5: (b, a) in q^-1 lists."""
    b1, a1 = second_order(2.0, 0.5, 0.1)
    b2, a2 = second_order(30.0, 0.5, 0.001)
    return np.convolve(b1, a2) + np.convolve(b2, a1), np.convolve(a1, a2), (b1, a1)


def test_band_limited_gramians_over_full_band_equal_lyapunov():
    b, a, _ = two_mode_system()
    am, bm, cm, _ = idf.ss_from_tf(b, a)
    wc = scipy.linalg.solve_discrete_lyapunov(am, bm @ bm.T)
    wo = scipy.linalg.solve_discrete_lyapunov(am.T, cm.T @ cm)
    wcb, wob = idf.band_limited_gramians(am, bm, cm, math.pi)
    np.testing.assert_allclose(wcb, wc, rtol=0, atol=1e-10 * np.abs(wc).max())
    np.testing.assert_allclose(wob, wo, rtol=0, atol=1e-10 * np.abs(wo).max())


def test_balanced_truncation_of_two_mode_system():
    b, a, (b1, a1) = two_mode_system()
    am, bm, cm, dm = idf.ss_from_tf(b, a)
    wc = scipy.linalg.solve_discrete_lyapunov(am, bm @ bm.T)
    wo = scipy.linalg.solve_discrete_lyapunov(am.T, cm.T @ cm)
    independent = np.sort(np.sqrt(np.linalg.eigvals(wc @ wo).real))[::-1]
    hsv = idf.hankel_singular_values(am, bm, cm)
    np.testing.assert_allclose(hsv, independent, rtol=1e-8)
    ar, br, cr, dr, sv = idf.balanced_truncation(am, bm, cm, dm, 2)
    np.testing.assert_allclose(sv, hsv, rtol=1e-10)
    # the reduced system is balanced: its Gramians are diag(sigma1, sigma2)
    wcr = scipy.linalg.solve_discrete_lyapunov(ar, br @ br.T)
    np.testing.assert_allclose(np.diag(wcr), hsv[:2], rtol=1e-3)
    # ... and the dominant HSVs are the 2 Hz mode's own (measured 0.0823, 0.0321 vs 0.0823, 0.0323)
    am1, bm1, cm1, _ = idf.ss_from_tf(b1, a1)
    np.testing.assert_allclose(hsv[:2], idf.hankel_singular_values(am1, bm1, cm1), rtol=0.01)
    assert hsv[2] < 0.03 * hsv[1]
    full = idf.ArxModel(a, b, U_OFF, DT)
    red = idf.reduce_arx(full, band_hz=None)
    # error bound of balanced truncation: |G - Gr| <= 2 (sigma3 + sigma4) at every frequency
    f = np.linspace(0.0, 50.0, 801)
    gap = np.abs(idf.frequency_response(full, f) - idf.frequency_response(red.model, f))
    assert gap.max() <= 2 * hsv[2:].sum()
    dominant = idf.ArxModel(a1, b1, U_OFF, DT)
    assert idf.max_relative_response_error(dominant, red.model, 6.0) < 0.02  # measured 0.015
    assert red.natural_frequency_hz == pytest.approx(2.0, rel=0.02)  # measured 1.968 Hz


def test_hankel_singular_values_match_python_control_after_tustin():
    control = pytest.importorskip("control")
    b, a, _ = two_mode_system()
    am, bm, cm, _ = idf.ss_from_tf(b, a)
    num_s, den_s = idf.tustin_d2c(b, a, DT)
    hsv_c = control.hsvd(control.tf2ss(control.tf(num_s, den_s)))  # bilinear map keeps HSVs
    np.testing.assert_allclose(idf.hankel_singular_values(am, bm, cm), hsv_c, rtol=1e-6)


def test_band_limited_reduction_keeps_in_band_mode_over_out_of_band_resonance():
    b1, a1 = B5, A5
    w2 = 2 * math.pi * 30.0
    b2, a2 = zoh([0.3 * 2 * 0.02 * w2, 0.0], [1.0, 2 * 0.02 * w2, w2**2])  # 30 Hz, zeta 0.02, peak 0.3
    full = idf.ArxModel(np.convolve(a1, a2), np.convolve(b1, a2) + np.convolve(b2, a1), U_OFF, DT)
    band = idf.reduce_arx(full, band_hz=10.0)
    ordinary = idf.reduce_arx(full, band_hz=None)
    assert ordinary.natural_frequency_hz == pytest.approx(30.0, rel=0.01)  # largest HSVs: the resonance
    assert band.natural_frequency_hz == pytest.approx(5.0, rel=0.01)  # measured 4.993 Hz
    assert band.damping == pytest.approx(0.6, rel=0.02)
    assert band.in_band_max_rel_error < 0.02  # measured 0.014


# --- Tustin --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "num_s, den_s",
    [
        ([987.0], [1.0, 37.7, 987.0]),
        ([0.2, 5.0, 300.0], [1.0, 20.0, 400.0]),
        ([3.0, 1.0, 2.0], [1.0, 6.0, 11.0, 6.0]),
    ],
)
def test_tustin_round_trip_and_scipy(num_s, den_s):
    nz, dz = idf.tustin_c2d(num_s, den_s, DT)
    bz, az, _ = scipy.signal.cont2discrete((num_s, den_s), DT, method="bilinear")
    np.testing.assert_allclose(nz, np.ravel(bz), atol=1e-12)
    np.testing.assert_allclose(dz, az, atol=1e-12)
    ns, ds = idf.tustin_d2c(nz, dz, DT)
    n = len(den_s)
    np.testing.assert_allclose(ds, den_s, rtol=1e-9)
    np.testing.assert_allclose(ns, np.concatenate([np.zeros(n - len(num_s)), num_s]), rtol=1e-9, atol=1e-9)


def test_continuous_model_matches_discrete_at_warped_frequency():
    m = idf.fit_arx(U_FIT, linear_plant(U_FIT), 2, 2, U_OFF, DT)
    b1, b2, a1, a2, d = idf.continuous_second_order(m)
    assert d != 0.0  # Tustin of a strictly proper discrete model has a feedthrough
    f = np.array([0.0, 1.0, 5.0, 10.0, 30.0])
    s = 1j * (2.0 / DT) * np.tan(math.pi * f * DT)
    gc = (b1 * s + b2) / (s**2 + a1 * s + a2) + d
    np.testing.assert_allclose(gc, idf.frequency_response(m, f), rtol=1e-9)
    assert b2 / a2 + d == pytest.approx(0.1, rel=1e-9)  # static gain 0.1 bar/%


# --- Hammerstein ---------------------------------------------------------------------------------


def test_hammerstein_noise_free_recovers_polynomial_and_dynamics():
    h = idf.fit_hammerstein(U_FIT, hammerstein_plant(U_FIT), 2, U_OFF, DT)
    np.testing.assert_allclose(h.a, A5, atol=1e-6)
    mean_phi = np.mean(phi_true(U_FIT))  # normalisation: mean phi over the fitting data = 1
    np.testing.assert_allclose(h.b, B5 * mean_phi, atol=1e-6)
    assert h.duty_range_pct == (U_FIT.min(), U_FIT.max())  # 40.0 .. 79.7 %
    grid = np.linspace(U_FIT.min(), U_FIT.max(), 9)
    np.testing.assert_allclose(h.phi(grid), phi_true(grid) / mean_phi, atol=1e-6)
    assert np.mean(h.phi(U_FIT)) == pytest.approx(1.0, abs=1e-12)


def test_hammerstein_noisy_selects_degree_and_recovers_5hz():
    rng = np.random.default_rng(3)
    yf = hammerstein_plant(U_FIT) + 0.05 * rng.standard_normal(U_FIT.size)
    yv = hammerstein_plant(U_VAL) + 0.05 * rng.standard_normal(U_VAL.size)
    h, scores = idf.select_hammerstein(U_FIT, yf, U_VAL, yv, range(0, 5), U_OFF, DT)
    assert h.degree == 2
    assert set(scores) == {0, 1, 2, 3, 4}
    f, z = idf.second_order_characteristics(h.a, DT)
    assert abs(f - 5.0) / 5.0 < 0.02 and abs(z - 0.6) / 0.6 < 0.05
    grid = np.linspace(40.0, 80.0, 9)
    true = idf.static_gain(idf.ArxModel(A5, B5, U_OFF, DT)) * phi_true(grid) * (grid - U_OFF)
    assert np.max(np.abs(idf.static_prediction(h, grid) - true)) < 0.05  # bar, over a 4.4 bar span
    # the paper's plain equation-error LS is biased by output noise at order 2 (why "sm" is default)
    h_ls = idf.fit_hammerstein(U_FIT, yf, 2, U_OFF, DT, method="ls")
    assert idf.second_order_characteristics(h_ls.a, DT)[0] > 7.0
    assert idf.simulation_mse(h, U_VAL, yv) < 0.5 * idf.simulation_mse(h_ls, U_VAL, yv)


def test_identify_metrics_and_steady_state(noisy_result):
    r = noisy_result
    for part in ("fit", "validation"):
        m = r.metrics[part]
        for key in ("mse_arx10", "mse_reduced", "mse_hammerstein"):
            assert 0.0 < m[key] < 0.02 and 0.0 < m["sim_" + key] < 0.05
        assert m["n_samples"] == 1024
        assert m["sim_mse_hammerstein"] < 0.2 * m["sim_mse_arx10"]  # the nonlinearity matters
    assert r.hammerstein.degree == 2
    assert r.reduced.natural_frequency_hz == pytest.approx(5.0, rel=0.05)
    assert r.hammerstein_natural_frequency_hz == pytest.approx(5.0, rel=0.02)
    grid = np.linspace(40.0, 80.0, 41)
    measured = 0.1 * phi_true(grid) * (grid - U_OFF)
    ss = idf.steady_state_comparison(r, grid, measured)
    assert ss["mse"]["hammerstein"] < 0.01 * ss["mse"]["arx10"]
    assert ss["reduced"] == pytest.approx(ss["arx10"], rel=0.05)


# --- model file and runtime ----------------------------------------------------------------------


def test_model_yaml_round_trip(noisy_result, tmp_path):
    exc = {
        "seed": 1,
        "n_samples": 1024,
        "n_sines": 50,
        "band_hz": [0.0, 10.0],
        "offset_pct": 60.0,
        "amplitude_pct": 20.0,
    }
    path = idf.write_model_yaml(
        noisy_result, tmp_path / "model.yaml", extra={"excitation": exc, "source": "test"}
    )
    raw = yaml.safe_load(path.read_text())
    assert raw["excitation"] == exc and raw["source"] == "test"
    model = load_actuator_model(path)
    r = noisy_result
    np.testing.assert_array_equal(model.arx_a, r.arx.a)
    np.testing.assert_array_equal(model.reduced_b, r.reduced.model.b)
    np.testing.assert_array_equal(model.hammerstein_poly, r.hammerstein.poly)
    assert model.continuous("hammerstein") == r.hammerstein_continuous
    assert model.continuous("reduced") == r.reduced_continuous
    assert model.reduced_natural_frequency_hz == r.reduced.natural_frequency_hz
    assert model.metrics["validation"]["mse_hammerstein"] == r.metrics["validation"]["mse_hammerstein"]
    grid = np.array([40.0, 55.0, 60.0, 72.5, 80.0])
    np.testing.assert_allclose(
        [model.nonlinearity(u) for u in grid], r.hammerstein.input_signal(grid), rtol=1e-12
    )
    assert model.nonlinearity(70.0, "reduced") == pytest.approx(10.0)
    assert model.static_pressure_bar(70.0) == pytest.approx(float(idf.static_prediction(r.hammerstein, 70.0)))
    assert dataclasses.replace(model, source="<memory>") == idf.actuator_from_result(
        r, extra={"excitation": exc}
    )


def _drop(d, dotted):
    *head, last = dotted.split(".")
    for k in head:
        d = d[k]
    del d[last]


def _set(d, dotted, value):
    *head, last = dotted.split(".")
    for k in head:
        d = d[k]
    d[last] = value


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: _drop(d, "arx.a"), "missing key 'arx.a'"),
        (
            lambda d: _drop(d, "reduced.continuous.feedthrough"),
            "missing key 'reduced.continuous.feedthrough'",
        ),
        (
            lambda d: _drop(d, "metrics.validation.mse_hammerstein"),
            "missing key 'metrics.validation.mse_hammerstein'",
        ),
        (lambda d: _drop(d, "excitation.seed"), "missing key 'excitation.seed'"),
        (lambda d: _set(d, "reduced.a", [1.0, 0.5]), "key 'reduced.a' must have 3 entries"),
        (lambda d: _set(d, "arx.b", [0.0, 1.0]), "key 'arx.b' must have 11 entries"),
        (lambda d: _set(d, "hammerstein.poly", ["x"]), "key 'hammerstein.poly[0]' must be a number"),
        (lambda d: _set(d, "hammerstein.a", [2.0, 0.1, 0.1]), "key 'hammerstein.a' must start with 1"),
        (lambda d: _set(d, "sample_time_s", -0.01), "key 'sample_time_s' must be > 0"),
        (lambda d: _set(d, "reduced.damping", float("nan")), "key 'reduced.damping' must be finite"),
        (lambda d: _set(d, "arx.na", 2.5), "key 'arx.na' must be a positive integer"),
    ],
)
def test_load_rejects_malformed_model(noisy_result, tmp_path, edit, message):
    data = idf.result_to_dict(noisy_result)
    edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError) as err:
        load_actuator_model(path)
    assert str(path) in str(err.value) and message in str(err.value)


def test_load_rejects_non_mapping_and_bad_yaml(tmp_path):
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="list.yaml: model file must be a YAML mapping"):
        load_actuator_model(p)
    q = tmp_path / "broken.yaml"
    q.write_text("arx: [1, 2\n")
    with pytest.raises(ValueError, match="broken.yaml: not valid YAML"):
        load_actuator_model(q)
    with pytest.raises(FileNotFoundError):
        load_actuator_model(tmp_path / "missing.yaml")
    d = tmp_path / "adir.yaml"
    d.mkdir()
    with pytest.raises(ValueError, match="adir.yaml: cannot read model file"):
        load_actuator_model(d)


@pytest.mark.parametrize("which", ["hammerstein", "reduced", "arx"])
def test_predictor_matches_lfilter(noisy_result, which):
    model = idf.actuator_from_result(noisy_result)
    b, a = model.discrete(which)
    duty = U_VAL[:300]
    v = model.nonlinearity_array(duty, which)
    pred = Predictor(model, which)
    pred.reset(0.0, 60.0)  # 0 bar at 60 %: rest
    out = np.array([pred.step(float(u)) for u in duty])
    np.testing.assert_allclose(out, scipy.signal.lfilter(b, a, v), rtol=0, atol=1e-12)
    # steady state at another duty: constant past input v(72 %) and output = static pressure
    pred.reset(None, 72.0)
    p_ss = model.static_pressure_bar(72.0, which)
    v0 = model.nonlinearity(72.0, which)
    n = len(a) - 1
    zi = scipy.signal.lfiltic(b, a, [p_ss] * n, [v0] * n)
    ref, _ = scipy.signal.lfilter(b, a, v, zi=zi)
    out = np.array([pred.step(float(u)) for u in duty])
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-10)
    pred.reset(None, 72.0)
    assert [pred.step(72.0) for _ in range(3)] == pytest.approx([p_ss] * 3, rel=1e-9)


def test_hammerstein_nonlinearity_is_clipped_outside_fitted_range(noisy_result):
    model: IdentifiedActuator = idf.actuator_from_result(noisy_result)
    lo, hi = model.hammerstein_duty_range_pct
    assert model.phi(hi + 15.0) == model.phi(hi)
    assert model.nonlinearity(hi + 10.0) == pytest.approx(model.phi(hi) * (hi + 10.0 - U_OFF))


# --- CSV -----------------------------------------------------------------------------------------


def _write_csv(path: Path, rows, header="t_s,duty_pct,pressure_bar"):
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def _rows(n=200, dt=0.01, extra=False):
    return [f"{k * dt:.6f},{60 + k % 7},{0.01 * k}" + (",x" if extra else "") for k in range(n)]


def test_csv_reader_reads_and_ignores_extra_columns(tmp_path):
    p = _write_csv(tmp_path / "d.csv", _rows(extra=True), header="t_s,duty_pct,pressure_bar,comment")
    notes: list[str] = []
    t, u, y = idf.read_identification_csv(p, notes=notes)
    assert t.size == 200 and u[3] == 63.0 and y[10] == pytest.approx(0.1)
    assert notes == []


def test_csv_reader_resamples_jittery_time_and_notes_other_rate(tmp_path):
    rng = np.random.default_rng(0)
    t = np.cumsum(np.full(300, 0.02) * (1 + 0.05 * rng.uniform(-1, 1, 300)))
    rows = [f"{tk:.6f},{60 + 10 * math.sin(tk)},{math.sin(tk)}" for tk in t]
    notes: list[str] = []
    t2, u2, y2 = idf.read_identification_csv(_write_csv(tmp_path / "j.csv", rows), notes=notes)
    dt = np.diff(t2)
    assert np.ptp(dt) < 1e-12 and dt[0] == pytest.approx(np.median(np.diff(t)), abs=2e-6)
    assert np.max(np.abs(y2 - np.sin(t2))) < 1e-3
    assert any("resampled linearly" in n for n in notes)
    assert any("not the TCU's 100 Hz" in n for n in notes)


@pytest.mark.parametrize(
    "rows, header, message",
    [
        (_rows(), "t_s,duty,pressure_bar", "missing column 'duty_pct'"),
        (
            _rows()[:5] + ["0.05,abc,0.1"] + _rows()[6:],
            "t_s,duty_pct,pressure_bar",
            "non-numeric value 'abc' in column 'duty_pct' at row 6",
        ),
        (
            _rows()[:9] + ["0.09,60,nan"] + _rows()[10:],
            "t_s,duty_pct,pressure_bar",
            "NaN in column 'pressure_bar' at row 10",
        ),
        (
            _rows()[:9] + ["0.09,60"] + _rows()[10:],
            "t_s,duty_pct,pressure_bar",
            "non-numeric value '' in column 'pressure_bar' at row 10",
        ),
        (_rows(50), "t_s,duty_pct,pressure_bar", "fewer than 90 samples (got 50)"),
        (
            _rows()[:20] + ["0.10,60,0"] + _rows()[21:],
            "t_s,duty_pct,pressure_bar",
            "non-monotone time at row 21",
        ),
    ],
)
def test_csv_reader_rejects_malformed(tmp_path, rows, header, message):
    p = _write_csv(tmp_path / "bad.csv", rows, header=header)
    with pytest.raises(ValueError) as err:
        idf.read_identification_csv(p)
    text = str(err.value)
    assert text.startswith(str(p) + ": ") and message in text and "\n" not in text


def test_csv_reader_rejects_empty_file(tmp_path):
    p = tmp_path / "empty.csv"
    p.write_text("")
    with pytest.raises(ValueError, match="empty.csv: empty file"):
        idf.read_identification_csv(p)


def test_reduction_of_unstable_full_model_keeps_in_band_mode(noisy_result, tmp_path):
    a2, b2 = np.array([1.0, 1.05]), np.array([0.0, 0.002])  # unstable real pole at z = -1.05 (Nyquist)
    full = idf.ArxModel(np.convolve(A5, a2), np.convolve(B5, a2) + np.convolve(b2, A5), U_OFF, DT)
    r = idf.reduce_arx(full)
    assert np.all(np.isnan(r.hankel_singular_values)) and "unstable" in r.notes[0]
    assert r.natural_frequency_hz == pytest.approx(5.0, rel=0.01)  # measured 4.967 Hz
    assert r.in_band_max_rel_error < 0.01
    data = idf.result_to_dict(noisy_result)
    data["reduced"]["hankel_singular_values"] = [float("nan")] * 3
    p = tmp_path / "nan.yaml"
    p.write_text(yaml.safe_dump(data))
    assert all(math.isnan(x) for x in load_actuator_model(p).hankel_singular_values)


# --- excitation amplitude profile, staircase and the two-experiment Hammerstein model ------------


def _line_amplitudes(u):
    spec = np.abs(np.fft.rfft(u - u.mean()))
    return spec[idf.multisine_bins()]


def test_multisine_pink_lines_fall_as_inverse_square_root_of_frequency():
    bins = idf.multisine_bins()
    amps = _line_amplitudes(idf.multisine(seed=4, line_amplitudes="pink"))
    np.testing.assert_allclose(amps / amps[0], np.sqrt(bins[0] / bins), rtol=1e-9)
    assert amps[0] / amps[-1] == pytest.approx(math.sqrt(102.0), rel=1e-9)  # 0.098 Hz vs 9.96 Hz line
    custom = np.linspace(2.0, 1.0, 50)
    amps_c = _line_amplitudes(idf.multisine(seed=4, line_amplitudes=custom))
    np.testing.assert_allclose(amps_c / amps_c[0], custom / custom[0], rtol=1e-9)
    with pytest.raises(ValueError, match="needs 50 finite non-negative values"):
        idf.multisine(line_amplitudes=np.ones(49))
    with pytest.raises(ValueError, match="'pink'"):
        idf.multisine(line_amplitudes="blue")


def test_staircase_levels_schedule_and_window_means():
    levels = idf.staircase_levels(40.0, 90.0, 2.5)
    assert levels.size == 42 and levels[0] == 40.0 and levels[20] == levels[21] == 90.0
    np.testing.assert_array_equal(levels, levels[::-1])  # up, then the same levels down
    duty, windows = idf.staircase(levels, hold_samples=50, ramp_samples=20, average_samples=20, start_pct=37.5)
    assert duty.size == 42 * 50 and len(windows) == 42
    assert duty[0] == pytest.approx(37.5 + 2.5 / 20) and duty[19] == 40.0  # linear ramp in, then hold
    assert duty[50 + 9] == pytest.approx(41.25)  # half-way up the second ramp
    np.testing.assert_array_equal(idf.staircase_means(duty, windows), levels)  # windows see the level only
    assert all(w.stop - w.start == 20 and w.stop == 50 * (i + 1) for i, w in enumerate(windows))
    with pytest.raises(ValueError):
        idf.staircase(levels, hold_samples=20, ramp_samples=20)


STAIR_U = idf.staircase_levels(40.0, 90.0, 2.5)
K_STATIC = idf.static_gain(idf.ArxModel(A5, B5, U_OFF, DT))  # 0.1 bar/%


def static_true(u):
    return K_STATIC * phi_true(u) * (u - U_OFF)


def test_fit_static_nonlinearity_recovers_polynomial_and_loo_error():
    poly = idf.fit_static_nonlinearity(STAIR_U, static_true(STAIR_U), 2, U_OFF)
    grid = np.linspace(40.0, 90.0, 11)
    np.testing.assert_allclose(np.polyval(poly, grid), K_STATIC * phi_true(grid), rtol=1e-9)
    assert idf.static_cv_rms(STAIR_U, static_true(STAIR_U), 2, U_OFF) < 1e-9
    assert idf.static_cv_rms(STAIR_U, static_true(STAIR_U), 1, U_OFF) > 0.05  # a quadratic phi is needed
    # PRESS equals brute-force leave-one-out
    rng = np.random.default_rng(1)
    noisy = static_true(STAIR_U) + 0.05 * rng.standard_normal(STAIR_U.size)
    errs = []
    for i in range(STAIR_U.size):
        keep = np.arange(STAIR_U.size) != i
        p_i = idf.fit_static_nonlinearity(STAIR_U[keep], noisy[keep], 3, U_OFF)
        errs.append(np.polyval(p_i, STAIR_U[i]) * (STAIR_U[i] - U_OFF) - noisy[i])
    assert idf.static_cv_rms(STAIR_U, noisy, 3, U_OFF) == pytest.approx(math.sqrt(np.mean(np.square(errs))), rel=1e-9)


def test_hammerstein_static_noise_free_recovers_dynamics_and_static_curve():
    h = idf.fit_hammerstein_static(U_FIT, hammerstein_plant(U_FIT), STAIR_U, static_true(STAIR_U), 2, U_OFF, DT)
    np.testing.assert_allclose(h.a, A5, atol=1e-8)
    assert h.duty_range_pct == (40.0, 90.0)  # phi's range is the staircase's, not the multisine's
    assert np.mean(h.phi(U_FIT)) == pytest.approx(1.0, abs=1e-12)
    grid = np.linspace(40.0, 90.0, 21)
    np.testing.assert_allclose(idf.static_prediction(h, grid), static_true(grid), rtol=1e-8, atol=1e-10)
    assert idf.simulation_mse(h, U_VAL, hammerstein_plant(U_VAL)) < 1e-15
    # the unit-static-gain LS on its own: exact for a linear plant with the right gain
    a, b = fits._dc_constrained_ls(U_FIT - U_OFF, linear_plant(U_FIT), 2, 2, K_STATIC)
    np.testing.assert_allclose(a, A5, atol=1e-8)
    np.testing.assert_allclose(b, B5, atol=1e-10)


def test_hammerstein_static_keeps_measured_steady_state_when_dynamic_gain_is_lower():
    """Excitation response 20 % below the steady-state map (what the flat multisine saw on the plant):
    the one-experiment fit takes the low gain, the two-experiment fit keeps the measured map."""
    y_fit, y_val = 0.8 * hammerstein_plant(U_FIT), 0.8 * hammerstein_plant(U_VAL)
    grid = np.linspace(45.0, 79.0, 18)  # inside the multisine's 40-79.7 % (phi is clipped outside)
    one = idf.fit_hammerstein(U_FIT, y_fit, 2, U_OFF, DT)
    np.testing.assert_allclose(idf.static_prediction(one, grid), 0.8 * static_true(grid), rtol=1e-6, atol=1e-9)
    two = idf.fit_hammerstein_static(U_FIT, y_fit, STAIR_U, static_true(STAIR_U), 2, U_OFF, DT)
    np.testing.assert_allclose(idf.static_prediction(two, grid), static_true(grid), rtol=1e-8, atol=1e-10)
    assert idf.prediction_mse(two, U_VAL, y_val) > idf.prediction_mse(one, U_VAL, y_val)  # the price


def test_identify_with_staircase_selects_degree_on_static_data_and_writes_it(tmp_path):
    rng = np.random.default_rng(5)
    stair_p = static_true(STAIR_U) + 0.01 * rng.standard_normal(STAIR_U.size)
    r = idf.identify(U_FIT, hammerstein_plant(U_FIT), U_VAL, hammerstein_plant(U_VAL), DT,
                     static_duty=STAIR_U, static_pressure=stair_p)
    assert r.hammerstein.degree == 2
    assert set(r.hammerstein_scores[2]) == {"pred_mse", "sim_mse", "static_cv_rms"}
    assert r.hammerstein_scores[1]["static_cv_rms"] > 5 * r.hammerstein_scores[2]["static_cv_rms"]
    assert r.static_experiment["rms_residual_bar"] < 0.012  # the 0.01 bar noise
    assert r.hammerstein_natural_frequency_hz == pytest.approx(5.0, rel=0.01)
    exc = {"seed": 1, "n_samples": 1024, "n_sines": 50, "band_hz": [0.0, 10.0], "offset_pct": 60.0,
           "amplitude_pct": 20.0}
    path = idf.write_model_yaml(r, tmp_path / "model.yaml", extra={"excitation": exc})
    raw = yaml.safe_load(path.read_text())
    assert raw["hammerstein"]["phi_source"] == "staircase"
    assert raw["hammerstein"]["static_experiment"]["duty_pct"] == [float(x) for x in STAIR_U]
    model = load_actuator_model(path)
    assert model.hammerstein_duty_range_pct == (40.0, 90.0)
    assert model.static_pressure_bar(75.0) == pytest.approx(float(static_true(75.0)), abs=0.01)
    plain = idf.identify(U_FIT, hammerstein_plant(U_FIT), U_VAL, hammerstein_plant(U_VAL), DT)
    assert plain.static_experiment is None and idf.result_to_dict(plain)["hammerstein"]["phi_source"] == "multisine"


def test_identify_cmd_staircase_schedule_windows_hold_the_levels():
    from hil.commands import identify as identify_cmd

    duty, levels, windows, part = identify_cmd.staircase_schedule(40.0, 90.0, 2.5, 0.01, 61.0, 1000)
    assert part == slice(1000, 1000 + 43 * 50)  # one hold at 37.5 % first, then 42 levels of 0.5 s
    assert duty[49] == 37.5 and duty[0] == pytest.approx(61.0 - 23.5 / 20)
    whole = np.concatenate([np.zeros(1000), duty])
    np.testing.assert_array_equal(idf.staircase_means(whole, windows), levels)


def test_identify_cmd_rejects_staircase_with_csv(tmp_path, capsys):
    from hil.cli import main

    u = np.concatenate([idf.multisine(seed=3, amplitude_pct=20.0), idf.multisine(seed=4, amplitude_pct=20.0)])
    p = scipy.signal.lfilter(B5, A5, u - U_OFF)
    csv = tmp_path / "bench.csv"
    csv.write_text("t_s,duty_pct,pressure_bar\n" + "".join(f"{k * DT:.4f},{a:.6f},{b:.6f}\n"
                                                           for k, (a, b) in enumerate(zip(u, p))))
    assert main(["identify", "--from-csv", str(csv), "--static-from-staircase", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "--static-from-staircase" in err and err.count("\n") == 1
