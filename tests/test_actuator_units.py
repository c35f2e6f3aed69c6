"""Actuator unit-to-unit spread and oil temperature: the named variations measured as ``hil plant-check
--variation NAME`` measures them (README "Plant model variations", the actuator spread table).

Simulated time, deterministic: each tolerance is half a unit of the README's last printed digit. ~8 s a
variation (the full characterisation), hence slow.
"""
import numpy as np
import pytest

from hil.core.config import load_bench_config
from hil.core.plant_assembly import scenario_plant_params
from hil.core.scenario import Scenario
from hil.studies.actuator_check import characterise

# name: zero-pressure duty %, hysteresis % duty, step natural frequency Hz, max pressure bar (rising),
# pressure at 70 % duty (mean of the rising and falling maps) bar
README = {
    "actuator_unit_b": (58.73, 4.22, 5.99, 4.10, 1.15),
    "actuator_unit_c": (61.51, 1.92, 5.24, 3.38, 0.75),
    "cold_oil": (59.47, 1.02, 3.23, 5.67, 1.05),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(README))
def test_variation_figures_are_the_readmes(name):
    params = scenario_plant_params(load_bench_config(), Scenario(variations=(name,), source="<test>")).actuator
    char = characterise(params)
    zero_pct, hysteresis_pct, f_hz, max_bar, p70_bar = README[name]
    assert char["zero_pressure_duty_pct"] == pytest.approx(zero_pct, abs=0.005)
    assert char["hysteresis_width_pct"] == pytest.approx(hysteresis_pct, abs=0.005)
    assert char["natural_frequency_hz"] == pytest.approx(f_hz, abs=0.005)
    assert char["max_pressure_bar"] == pytest.approx(max_bar, abs=0.005)
    duty = np.asarray(char["map_duty_pct"])
    mid = 0.5 * (np.asarray(char["map_pressure_up_bar"]) + np.asarray(char["map_pressure_down_bar"]))
    assert mid[duty == 70.0][0] == pytest.approx(p70_bar, abs=0.005)


def test_the_units_differ_from_the_nominal_one_in_the_stated_parameters_only():
    """Each unit changes only actuator parameters, each within the tolerance its comment in configs/default.yaml
    states (relative change of the nominal value)."""
    cfg = load_bench_config()
    nominal = cfg.plant.actuator
    tolerance = {"cv_spring_preload_N": 0.02, "sol_exhaust_area_mm2": 0.02, "coil_resistance_ohm": 0.015,
                 "cv_coulomb_friction_N": 0.40, "cv_overlap_mm": 0.01 / 0.08, "cv_dashpot_N_s_per_m": 0.15,
                 "engage_drain_lpm_per_bar": 0.25, "chamber_bulk_modulus_bar": 0.15}
    for name in ("actuator_unit_b", "actuator_unit_c"):
        plant = scenario_plant_params(cfg, Scenario(variations=(name,), source="<test>"))
        assert plant.vehicle == cfg.plant.vehicle and plant.clutch == cfg.plant.clutch  # mechanics nominal
        unit = plant.actuator
        changed = {k for k in tolerance if getattr(unit, k) != getattr(nominal, k)}
        assert changed == set(tolerance), name
        for key, rel in tolerance.items():
            assert abs(getattr(unit, key) / getattr(nominal, key) - 1.0) <= rel + 1e-9, (name, key)
        assert unit.oil_temp_degC == nominal.oil_temp_degC and unit.pwm_ripple == nominal.pwm_ripple
