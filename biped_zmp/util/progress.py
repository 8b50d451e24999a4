"""Progress of the long commands: a bar with an ETA on a terminal, plain lines elsewhere.

``Progress(total, label)`` counts steps.  On a terminal it redraws one line with ``\\r``,
``label [#####.....] 12/60 ETA 1m20s message``, at most about ten times a second; anywhere
else (a pipe, a CI log, a test's ``io.StringIO``) it writes each step's message as one plain
line, so logs read the same with or without it.  ``quiet=True`` writes nothing.
"""

from __future__ import annotations

import shutil
import sys
import time

__all__ = ["Progress", "format_duration"]


def format_duration(seconds: float) -> str:
    """``45s``, ``1m20s``, ``2h05m``: a remaining time, rounded to the second."""
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


class Progress:
    """A step counter drawn as a bar on a terminal and as plain lines elsewhere.

    Parameters
    ----------
    total : int
        Steps expected (at least 1 is shown).
    label : str
        Leads the bar.
    stream : text file, optional
        Where to write (default ``sys.stderr``, looked up at each construction so captured
        streams work).  A bar is drawn only when ``stream.isatty()`` is true.
    quiet : bool
        Write nothing at all.
    timestamps : bool
        Prefix each plain line with ``[   12.3 s] ``, the seconds since construction.
    clock : callable
        Seconds, monotonic (a fake one in tests).
    min_interval_s : float
        Shortest time between two redraws of the bar (the last step always redraws).
    width : int
        Characters inside the brackets.
    """

    def __init__(
        self,
        total: int,
        label: str,
        stream=None,
        quiet: bool = False,
        *,
        timestamps: bool = False,
        clock=time.monotonic,
        min_interval_s: float = 0.1,
        width: int = 20,
    ):
        self.total = max(0, int(total))
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.quiet = bool(quiet)
        self.timestamps = bool(timestamps)
        self.clock = clock
        self.min_interval_s = float(min_interval_s)
        self.width = int(width)
        self.done = 0
        # Steps finished before this run (resumed from a cache): counted in the bar, left out
        # of the rate so the ETA reflects this run's speed.
        self.skipped = 0
        self.message = ""
        self.start_s = clock()
        self._last_draw_s = None
        self._drawn = False
        self._closed = False
        isatty = getattr(self.stream, "isatty", None)
        try:
            self.tty = bool(isatty()) if isatty is not None else False
        except (ValueError, OSError):  # a closed or detached stream
            self.tty = False

    # -------------------------------------------------------------------------------- steps
    def advance(self, n: int = 1, message: str = "") -> None:
        """Count ``n`` more finished steps; ``message`` says what finished."""
        self.done += int(n)
        if message:
            self.message = message
        if self.quiet:
            return
        if not self.tty:
            if message:
                self._line(message)
            return
        now = self.clock()
        last = self._last_draw_s
        if last is None or now - last >= self.min_interval_s or self.done >= self.total:
            self._draw(now)

    def skip(self, n: int) -> None:
        """Count ``n`` steps already finished before this run (no line, not in the rate)."""
        self.done += int(n)
        self.skipped += int(n)

    def note(self, message: str) -> None:
        """Write ``message`` as a line of its own without counting a step."""
        if self.quiet:
            return
        if not self.tty:
            self._line(message)
            return
        self._write("\r\x1b[2K" + message + "\n")
        if self._drawn:
            self._draw(self.clock())

    __call__ = note  # stands in for a ``print``-like progress callback

    def close(self) -> None:
        """Finish: on a terminal, draw the bar a last time and end its line."""
        if self._closed:
            return
        self._closed = True
        if self.quiet or not self.tty:
            return
        self._draw(self.clock())
        self._write("\n")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # ------------------------------------------------------------------------------ drawing
    def eta_s(self, now: float | None = None) -> float | None:
        """Seconds left at this run's rate, or None before the first step of this run."""
        now = self.clock() if now is None else now
        ran = self.done - self.skipped
        if ran <= 0:
            return None
        return (now - self.start_s) / ran * max(0, self.total - self.done)

    def bar(self, now: float | None = None) -> str:
        """The bar line, without ``\\r``."""
        total = max(1, self.total)
        filled = min(self.width, int(self.width * min(self.done, total) / total))
        eta = self.eta_s(now)
        text = (
            f"{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
            f"{self.done}/{self.total} ETA {'--' if eta is None else format_duration(eta)}"
        )
        return f"{text} {self.message}" if self.message else text

    def _draw(self, now: float) -> None:
        # One screen line: a wrapped line could not be redrawn with a carriage return.
        columns = shutil.get_terminal_size((80, 24)).columns
        self._write("\r\x1b[2K" + self.bar(now)[: max(20, columns - 1)])
        self._last_draw_s = now
        self._drawn = True

    def _line(self, message: str) -> None:
        if self.timestamps:
            message = f"[{self.clock() - self.start_s:7.1f} s] {message}"
        self._write(message + "\n")

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()
