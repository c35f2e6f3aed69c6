"""Progress lines with an ETA, on a simulated clock: on a terminal in place, in a log a line now and then."""
import io

from hil.core.progress import Progress, format_progress


class Clock:
    def __init__(self):
        self.t_s = 0.0

    def __call__(self):
        return self.t_s


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_format_states_done_share_and_eta():
    assert format_progress("study", 10, 40, 5.0) == "study [#####---------------] 10/40  25 %  5.0 s, ETA 15.0 s"
    assert format_progress("study", 0, 40, 0.0).endswith("0/40  0 %  0.0 s, ETA -")


def test_a_terminal_gets_one_line_rewritten_at_the_refresh_rate():
    clock, tty = Clock(), Tty()
    progress = Progress(80, "mc", stream=tty, refresh_s=0.5, time_fn=clock)
    for _ in range(80):
        clock.t_s += 0.125  # exact in binary: the refreshes fall at 0.125 + 0.5 k s
        progress.advance()
    progress.close()
    out = tty.getvalue()
    assert out.count("\r") == 21 and out.endswith("80/80  100 %  10.0 s, ETA 0.0 s\n")  # 20 refreshes + final


def test_a_log_gets_nothing_unless_asked_then_a_line_every_log_interval_and_short_work_stays_silent():
    clock, plain = Clock(), io.StringIO()
    silent = Progress(10, "run", stream=plain, time_fn=clock)  # a pipe or log: stderr stays the errors'
    for _ in range(10):
        clock.t_s += 1.0
        silent.advance()
    silent.close()
    assert plain.getvalue() == ""
    clock, log = Clock(), io.StringIO()
    progress = Progress(80, "batch", stream=log, log_every_s=3.0, time_fn=clock)
    for _ in range(80):
        clock.t_s += 0.125
        progress.advance()
    progress.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and len(lines) == 5 and lines[-1].startswith("batch [####")  # 0.125, 3.125, 6.125, 9.125 s + final
    quiet_log = io.StringIO()
    short = Progress(10, "run", stream=quiet_log, log_every_s=3.0, delay_s=2.0, time_fn=clock)
    for _ in range(10):
        clock.t_s += 0.1
        short.advance()
    short.close()
    assert quiet_log.getvalue() == ""  # done within the delay: nothing printed
