"""Progress on stderr: a one-line bar on a terminal, plain lines otherwise, or nothing.

``Progress.on(stream, total, quiet=..., as_json=...)`` picks the form: quiet (``--quiet``,
or ``--json`` on a terminal, where a bar would mix with what people read) prints nothing;
a terminal gets ``[#######.......] 3/20 12.4s  last item`` redrawn in place; anything
else (a log, a CI pipe) gets the plain line per step, as before.
"""
from __future__ import annotations

import re
import shutil
import time
from typing import TextIO

WIDTH = 24
_COUNT = re.compile(r"^\[\d+/\d+\] ")      # a plain line's own "[3/20] " (the bar shows it)


class Progress:
    """Steps of a run of ``total`` items; ``step(done, line)`` after each one."""

    def __init__(self, stream: TextIO, total: int, mode: str) -> None:
        self.stream, self.total, self.mode = stream, max(1, total), mode
        self.t0 = time.perf_counter()
        self.drawn = False

    @classmethod
    def on(cls, stream: TextIO, total: int, *, quiet: bool, as_json: bool = False) -> "Progress":
        tty = bool(getattr(stream, "isatty", lambda: False)())
        mode = "quiet" if quiet or (as_json and tty) else ("bar" if tty else "lines")
        return cls(stream, total, mode)

    def bar(self, done: int, label: str) -> str:
        """The bar line for ``done`` of ``total`` (clipped to the terminal width)."""
        done = min(max(done, 0), self.total)
        fill = round(WIDTH * done / self.total)
        text = (f"[{'#' * fill}{'.' * (WIDTH - fill)}] {done}/{self.total} "
                f"{time.perf_counter() - self.t0:.1f}s  {_COUNT.sub('', label)}")
        return text[:max(20, shutil.get_terminal_size((80, 24)).columns - 1)]

    def step(self, done: int, line: str) -> None:
        if self.mode == "lines":
            self.stream.write(line + "\n")
        elif self.mode == "bar":
            self.stream.write("\r\x1b[K" + self.bar(done, line))
            self.drawn = True
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line (so what follows starts on a fresh one)."""
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False
