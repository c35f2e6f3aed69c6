"""read_signals_csv: numpy's reader for plain-number files, csv.reader + float() for the rest; the same arrays
bit for bit (NaN for an empty field), or the same error."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hil.core import recorder
from hil.core.signal_log import CsvSignalSink


def by_csv_reader(text: str) -> dict[str, np.ndarray]:
    header, arr = recorder._rows_table(text)
    return {name: arr[:, i] for i, name in enumerate(header)}


def assert_same(ours: dict, theirs: dict) -> None:
    assert list(ours) == list(theirs)
    for name in ours:
        assert ours[name].dtype == theirs[name].dtype == np.float64 and ours[name].shape == theirs[name].shape
        assert ours[name].view(np.uint64).tolist() == theirs[name].view(np.uint64).tolist(), name


VALUE = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6), st.just(math.nan))


@settings(max_examples=150, deadline=None)
@given(n_columns=st.integers(2, 8), rows=st.data())
def test_a_signal_sinks_file_reads_as_csv_reader_and_float_read_it(tmp_path_factory, n_columns, rows):
    table = rows.draw(st.lists(st.tuples(*[VALUE] * n_columns), min_size=1, max_size=40))
    path = tmp_path_factory.mktemp("csv") / "signals.csv"
    sink = CsvSignalSink(str(path))
    sink.start(("t_s",) + tuple(f"c{i}" for i in range(1, n_columns)))
    for row in table:
        sink.append(row)
    sink.close()
    text = path.read_bytes().decode()
    assert recorder._numeric_table(text) is not None  # the fast path reads it
    assert_same(recorder.read_signals_csv(str(path)), by_csv_reader(text))


@pytest.mark.parametrize("text", [
    "t_s,x\n0,1\n0.01,\n",  # LF line ends
    "t_s,x\r\n0,1\r\n,2",  # no line end at the end, an empty first field
    "t_s,x,y\r\n,,\r\n1e5,-inf,nan\r\n",  # a row of empty fields
    't_s,"x"\r\n0,1\r\n',  # quotes: csv.reader's
    "t_s,x\r\n0,1\r\n\r\n0.02,3\r\n",  # a blank line
    "t_s\r\n0\r\n\r\n",  # one column
    "t_s,x\r\n",  # the header only
    "t_s,x\r\n0,1,2\r\n",  # a row longer than the header
    "t_s,x\r\n0,1\r\n0\r\n",  # a ragged file
    "t_s,x\r\n0,#1\r\n",  # not a number
    "t_s,x\r\n0,1e\r\n",  # nor is this
    "t_s,x\r\n0, 1\r\n",  # a space float() takes
    "t_s,x\r\n0,1_0\r\n",  # an underscore float() takes
    "t_s,x\r\n0,0x10\r\n",
    "",
])
def test_any_other_file_reads_or_fails_as_with_csv_reader(tmp_path, text):
    path = tmp_path / "signals.csv"
    path.write_bytes(text.encode())
    try:
        theirs = by_csv_reader(text)
    except Exception as exc:  # noqa: BLE001 -- whatever the csv.reader path raises, ours raises too
        with pytest.raises(type(exc)):
            recorder.read_signals_csv(str(path))
        return
    assert_same(recorder.read_signals_csv(str(path)), theirs)


def test_the_fast_path_takes_the_bench_file_and_leaves_the_others():
    assert recorder._numeric_table("t_s,x\r\n0,1\r\n0.01,\r\n")[1].tolist()[1][0] == 0.01
    assert recorder._numeric_table("t_s,x\r\n0, 1\r\n") is None and recorder._numeric_table('t_s,"x"\r\n0,1\r\n') is None
