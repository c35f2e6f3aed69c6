"""signals.csv rows written by one % format per row (CsvRowFormat) are the lines csv.writer writes for csv_fields."""
import csv
import io
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hil.core.signal_log import CsvRowFormat, CsvSignalSink, csv_fields
from tcc_can.enums import ObserverStatus, TccMode


def csv_writer_line(row: tuple) -> str:
    buffer = io.StringIO(newline="")
    csv.writer(buffer).writerow(csv_fields(row))
    return buffer.getvalue()


VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**20, 10**20), st.booleans(),
                   st.sampled_from(list(TccMode)), st.sampled_from(list(ObserverStatus)),
                   st.floats(allow_nan=True).map(np.float64))


@settings(max_examples=400, deadline=None)
@given(st.lists(VALUES, min_size=2, max_size=30).map(tuple))
def test_a_row_of_numbers_is_the_csv_writers_line(row):
    assert CsvRowFormat().line(row) == csv_writer_line(row)


def test_nan_is_an_empty_field_and_the_values_read_as_the_writer_gives_them():
    row = (0.01, math.nan, 80, -0.0, 1e-300, math.inf, -math.nan, 2233.123456789, True, TccMode.SLIP_CONTROL)
    line = CsvRowFormat().line(row)
    assert line == "0.01,,80,-0,1e-300,inf,,2233.12,True,1\r\n" == csv_writer_line(row)


def test_rows_it_has_no_template_for_go_to_the_csv_writer(tmp_path):
    fmt = CsvRowFormat()
    assert fmt.line((math.nan,)) is None  # csv.writer quotes a lone empty field: ""
    assert fmt.line((1.0, "x")) is None and fmt.line((1.0, None)) is None
    assert fmt.line([1.0, 2]) == "1,2\r\n"  # a list is a row too
    path = tmp_path / "signals.csv"
    sink = CsvSignalSink(str(path))
    sink.start(("t_s", "x", "note"))
    rows = [(0.0, 1.5, 3), (0.01, math.nan, None), (0.02, 2.5, "a,b"), (0.03, 1 / 3, 4)]
    for row in rows:
        sink.append(row)
    sink.close()
    assert path.read_bytes().decode() == "t_s,x,note\r\n" + "".join(csv_writer_line(row) for row in rows)
    assert path.read_text().splitlines()[3] == '0.02,2.5,"a,b"'
