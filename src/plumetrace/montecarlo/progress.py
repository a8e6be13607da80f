"""Progress of an experiment on stderr: a tqdm bar (missions, rate, ETA) on a terminal, plain lines otherwise."""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import Any, TextIO


class MissionProgress:
    """Counts finished missions. On a terminal: a tqdm bar with rate and ETA and the ok/error/declared counts;
    elsewhere (a log file, CI): one line every ``line_every_s`` seconds and at the end; ``enabled=False``: silent.
    """

    def __init__(
        self,
        total: int,
        label: str,
        *,
        enabled: bool | None = None,
        stream: TextIO | None = None,
        line_every_s: float = 30.0,
    ) -> None:
        self.total = total
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled if enabled is not None else True
        self.tty = self.enabled and bool(getattr(self.stream, "isatty", lambda: False)())
        self.line_every_s = line_every_s
        self.done = self.errors = self.declared = 0
        self._t0 = time.monotonic()
        self._last_line = self._t0
        self._bar: Any = None

    def __enter__(self) -> MissionProgress:
        if self.tty:
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total, desc=self.label, unit="mission", file=self.stream, dynamic_ncols=True, smoothing=0.1
            )
        return self

    def update(self, rows: list[dict[str, Any]]) -> None:
        self.done += len(rows)
        self.errors += sum(1 for r in rows if r.get("status") != "ok")
        self.declared += sum(1 for r in rows if r.get("declared"))
        if self._bar is not None:
            self._bar.set_postfix(declared=self.declared, errors=self.errors, refresh=False)
            self._bar.update(len(rows))
        elif self.enabled and time.monotonic() - self._last_line >= self.line_every_s:
            self._line()

    def _line(self) -> None:
        self._last_line = time.monotonic()
        elapsed = self._last_line - self._t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        print(
            f"{self.label}: {self.done}/{self.total} missions ({self.errors} errors, {self.declared} declared), "
            f"{60.0 * rate:.1f} missions/min, ETA {_fmt_duration(eta)}",
            file=self.stream,
            flush=True,
        )

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self.enabled and self.total:
            self._line()


def _fmt_duration(seconds: float) -> str:
    if seconds != seconds:  # nan
        return "?"
    m, s = divmod(round(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s"
