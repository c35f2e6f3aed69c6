"""The shipped WLTC class 3b trace against the regulation's figures (GTR No. 15: 1800 s, v_max 131.3 km/h,
23.27 km; the sum of the 1 Hz samples is the wltp package's checksum 83758.6 km/h)."""
import pytest

from hil.core.config_loader import ConfigError
from hil.core.drive_cycle import load_speed_trace


def test_wltc_class3b_length_max_speed_distance():
    trace = load_speed_trace("wltc_class3b")
    assert len(trace.t_s) == 1801 and trace.t_s[0] == 0.0 and trace.duration_s == 1800.0
    assert max(trace.speed_kph) == 131.3
    assert trace.distance_km() == pytest.approx(23.27, abs=0.005)
    assert sum(trace.speed_kph) == pytest.approx(83758.6, abs=0.05)
    assert trace.speed_kph[0] == trace.speed_kph[-1] == 0.0


def test_unknown_cycle_and_bad_rows_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="known: wltc_class3b"):
        load_speed_trace("nedc-nope")
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,speed_kph\n0,0\n0,5\n")
    with pytest.raises(ConfigError, match="row 3"):
        load_speed_trace(str(bad))
