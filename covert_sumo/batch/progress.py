"""The progress line of a batch: finished/total, failures, elapsed time and an ETA.

One line on stderr, rewritten in place on a terminal and printed every ``every_s`` seconds
otherwise. The ETA comes from the mean wall time of the runs finished so far per (kind,
planner, slots) class, so a grid mixing fast synthetic runs and slow SUMO runs is estimated
class by class.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, TextIO

from .scenario import RunSpec


def _fmt_duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "--:--"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


def _cost_class(spec: RunSpec) -> tuple[Any, ...]:
    c = spec.config
    world = c.get("road") or c.get("sim") or {}
    return (spec.kind, c["planner"]["name"], world.get("slots", world.get("slots_to_finish")))


class Progress:
    """Progress bar with ETA on a text stream (see the module docstring)."""

    def __init__(self, name: str, todo: list[RunSpec], already_done: int, total: int, workers: int,
                 stream: TextIO | None = None, enabled: bool = True, every_s: float = 10.0) -> None:
        self.name, self.total, self.workers = name, total, max(1, workers)
        self.done0 = already_done
        self.finished = 0
        self.failed = 0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = every_s
        self.t0 = time.monotonic()
        self._last = -1e9
        self._printed = ""
        self.remaining: dict[tuple[Any, ...], int] = {}
        for spec in todo:
            self.remaining[_cost_class(spec)] = self.remaining.get(_cost_class(spec), 0) + 1
        self.wall: dict[tuple[Any, ...], list[float]] = {}
        self._classes = {spec.key: _cost_class(spec) for spec in todo}

    def eta_s(self) -> float:
        """Estimated time left [s]: remaining runs at their classes' observed wall times (NaN before any)."""
        if not any(self.remaining.values()):
            return 0.0
        if self.finished == 0:
            return float("nan")
        all_walls = [w for ws in self.wall.values() for w in ws]
        overall = sum(all_walls) / len(all_walls)
        work = sum(n * (sum(self.wall[c]) / len(self.wall[c]) if self.wall.get(c) else overall)
                   for c, n in self.remaining.items())
        elapsed = time.monotonic() - self.t0
        # calibrate the per-run wall times to the observed throughput (parallelism, contention)
        done_work = sum(all_walls)
        rate = elapsed / done_work if done_work > 0 else 1.0 / self.workers
        return work * rate

    def line(self) -> str:
        """Progress line: bar, counts, elapsed time and ETA."""
        n = self.done0 + self.finished
        frac = n / self.total if self.total else 1.0
        width = 24
        bar = "#" * int(round(frac * width)) + "." * (width - int(round(frac * width)))
        fails = f", {self.failed} failed" if self.failed else ""
        skipped = f", {self.done0} already done" if self.done0 else ""
        return (f"batch {self.name}: [{bar}] {n}/{self.total} {100 * frac:5.1f} %{skipped}{fails}  "
                f"elapsed {_fmt_duration(time.monotonic() - self.t0)}  ETA {_fmt_duration(self.eta_s())}")

    def update(self, key: str, status: str, wall_s: float) -> None:
        """Count a finished run and show the progress.

        Parameters
        ----------
        key : str
            The run's key.
        status : str
            Its status (``"ok"`` or a failure).
        wall_s : float
            Its wall time [s] (calibrates the ETA).
        """
        cls = self._classes.get(key)
        if cls is not None:
            self.remaining[cls] = max(0, self.remaining.get(cls, 0) - 1)
            self.wall.setdefault(cls, []).append(max(wall_s, 1e-6))
        self.finished += 1
        self.failed += status != "ok"
        self.show()

    def show(self, force: bool = False) -> None:
        """Show the progress line: in place on a terminal, else at most every ``every_s`` seconds.

        Parameters
        ----------
        force : bool
            Print now even if ``every_s`` has not passed (non-terminal streams).
        """
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K")
            self.stream.flush()
        elif force or now - self._last >= self.every_s:
            self._print(self.line())
            self._last = now

    def _print(self, text: str) -> None:
        if text != self._printed:
            self.stream.write(text + "\n")
            self.stream.flush()
            self._printed = text

    def close(self) -> None:
        """Show the final progress line."""
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K\n")
            self.stream.flush()
        else:
            self._print(self.line())
