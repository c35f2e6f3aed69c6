"""Progress with an ETA for long offline work: lockstep runs, studies, scenario tests, batches, Monte Carlo.

``Progress(total, label)``; ``advance(n)`` as work is done; ``close()`` at the end. On a terminal one line is
rewritten in place (``\\r``) at most ``refresh_s`` apart: ``label [#####-----] 12/40  30 %  3.2 s, ETA 7.5 s``.
Elsewhere (a CI log, a pipe, a script reading stderr) nothing is printed unless ``log_every_s`` is given
(then a plain line at most that often): stderr stays what scripts parse, errors in one line. ``quiet=True``
prints nothing, and nothing is printed before ``delay_s`` has passed (work that ends sooner stays silent). The ETA is the elapsed time per unit so far times the units left.
(Written here, not taken from ``rich``/``tqdm``: one line of output does not justify a dependency of every
install; ``time_fn`` and ``stream`` are injectable, so the tests run on a simulated clock.)
"""
from __future__ import annotations

import sys
import time

BAR_WIDTH = 20


def format_progress(label: str, done: int, total: int, elapsed_s: float) -> str:
    """``label [####------] done/total  pct %  elapsed s, ETA s`` (ETA ``-`` before the first unit)."""
    share = 0.0 if total <= 0 else min(1.0, done / total)
    filled = int(round(share * BAR_WIDTH))
    eta = f"{elapsed_s / done * (total - done):.1f} s" if done > 0 else "-"
    return (f"{label} [{'#' * filled}{'-' * (BAR_WIDTH - filled)}] {done}/{total}  {100 * share:.0f} %  "
            f"{elapsed_s:.1f} s, ETA {eta}")


class Progress:
    def __init__(self, total: int, label: str, stream=None, quiet: bool = False, refresh_s: float = 0.2,
                 log_every_s: float | None = None, delay_s: float = 0.0, time_fn=time.monotonic):
        self.total, self.label, self.quiet = int(total), label, quiet
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        if not self.tty and log_every_s is None:
            self.quiet = True
        self.interval_s = refresh_s if self.tty else (log_every_s or 0.0)
        self.time_fn = time_fn
        self.delay_s = delay_s
        self.start_s = time_fn()
        self.done = 0
        self._last_print_s: float | None = None
        self._printed_done = -1  # the count the last printed line showed
        self._width = 0

    def _print(self, final: bool = False) -> None:
        self._printed_done = self.done
        line = format_progress(self.label, self.done, self.total, self.time_fn() - self.start_s)
        if self.tty:
            self.stream.write("\r" + line + " " * max(0, self._width - len(line)) + ("\n" if final else ""))
            self._width = len(line)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def advance(self, n: int = 1) -> None:
        self.done += n
        if self.quiet:
            return
        now_s = self.time_fn()
        if now_s - self.start_s < self.delay_s:
            return
        if self._last_print_s is None or now_s - self._last_print_s >= self.interval_s:
            self._last_print_s = now_s
            self._print()

    def close(self) -> None:
        """The final line (it stays on screen), if a line was printed before (silent work stays silent)."""
        if self.quiet:
            return
        if self._last_print_s is None:
            return
        if self.tty:
            self._print(final=True)
        elif self._printed_done != self.done:  # a log line already showing the end is not repeated
            self._print()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
