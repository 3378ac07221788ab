"""Plain progress lines for logs: a long command whose stderr is not a terminal (a CI log) says
how far it is at least every ``EDSR_PROGRESS_S`` seconds (default 10); on a terminal the
commands show a rich progress bar instead.

Example
-------
>>> import io
>>> clock = iter([0.0, 4.0, 11.0, 30.0]).__next__
>>> out = io.StringIO()
>>> line = ProgressLine("falsify", stream=out, interval_s=10.0, clock=clock)
>>> line.update("3 sims")  # 4 s after the start: too soon
>>> line.update("7 sims")  # 11 s: printed
>>> out.getvalue()
'falsify: 7 sims (11 s)\\n'
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections.abc import Callable
from typing import IO

#: Longest silence, in seconds, of a long command in a log (issue 15: at least every 10 s).
DEFAULT_INTERVAL_S = 10.0


#: Shortest time between two lines the heartbeat prints (s).
HEARTBEAT_MIN_S = 1.0


def seconds_from_env(name: str, default: float, *, zero: bool) -> float:
    """Environment variable ``name`` when it is a finite number >= 0 (> 0 unless ``zero``),
    else ``default``."""
    try:
        value = float(os.environ.get(name, default))
    except ValueError:
        return default
    return value if math.isfinite(value) and (value > 0 or (zero and value == 0)) else default


def interval_from_env() -> float:
    """``EDSR_PROGRESS_S`` when it is a number >= 0, else :data:`DEFAULT_INTERVAL_S`."""
    return seconds_from_env("EDSR_PROGRESS_S", DEFAULT_INTERVAL_S, zero=True)


def stderr_is_terminal() -> bool:
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


class ProgressLine:
    """Writes ``LABEL: STATUS (ELAPSED s)`` to ``stream`` once ``interval_s`` has passed since
    the previous line (or the start).

    :meth:`update` sets the status and prints when due; used as a context manager, a
    heartbeat thread also prints when due, so one slow step cannot make the log go quiet.

    Parameters
    ----------
    label
        The command, e.g. ``falsify``.
    stream
        Default: ``sys.stderr`` at the time of each write.
    interval_s
        Default: :func:`interval_from_env`.
    clock
        Seconds, monotonic (``time.monotonic``); tests pass a fake one.
    """

    def __init__(self, label: str, *, stream: IO[str] | None = None,
                 interval_s: float | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.label = label
        self.stream = stream
        self.interval_s = interval_from_env() if interval_s is None else interval_s
        self.clock = clock
        self.status = "starting"
        self.lines = 0
        self._lock = threading.Lock()
        self._t0 = self._last = clock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def update(self, status: str) -> None:
        """Set the status; print it if the interval has passed."""
        with self._lock:
            self.status = status
        self._print_when_due(self.interval_s)

    def poll(self) -> None:
        """Print the current status again if the interval, and at least
        :data:`HEARTBEAT_MIN_S`, has passed (the heartbeat thread's call: at
        ``EDSR_PROGRESS_S=0`` every update prints, but an unchanged status is not repeated
        more than once a second)."""
        self._print_when_due(max(self.interval_s, HEARTBEAT_MIN_S))

    def _print_when_due(self, interval_s: float) -> None:
        with self._lock:
            now = self.clock()
            if now - self._last < interval_s:
                return
            self._last = now
            stream = self.stream or sys.stderr
            stream.write(f"{self.label}: {self.status} ({now - self._t0:.0f} s)\n")
            stream.flush()
            self.lines += 1

    def __enter__(self) -> ProgressLine:
        def beat() -> None:
            while not self._stop.wait(min(max(self.interval_s, 0.05), 1.0)):
                self.poll()

        self._thread = threading.Thread(target=beat, name=f"{self.label}-progress", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
