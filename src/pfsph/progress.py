"""Live progress line for long runs: step, simulated time, steps/s, ETA, max |v| and
max |rho/rho0 - 1|.  On a terminal the line is redrawn in place; otherwise (logs,
CI) a line is printed every ``log_interval`` seconds."""
from __future__ import annotations

import sys
import time


def _clock(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):
        return "--:--"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h:d}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """Progress of a run of ``total_steps`` steps.  With ``end_time`` (an adaptive time
    step: the end time decides, and ``total_steps`` is only the estimate made at the
    start) the bar and the ETA follow the simulated time instead, so they stay right
    when the step shrinks during fast motion."""

    def __init__(self, total_steps: int, *, enabled=True, start_step=0, end_time=None,
                 start_time=0.0, stream=None, refresh=0.25, log_interval=10.0, label="",
                 lines=False):
        self.total = max(int(total_steps), 1)
        self.end_time = end_time if end_time and end_time > 0 else None
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.label = f"{label}: " if label else ""     # e.g. the run's name in a sweep's log
        # lines: a line every log_interval even on a terminal (a sweep's runs share it)
        self.tty = not lines and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.refresh = refresh if self.tty else log_interval
        self.start_step = start_step
        self.start_time = start_time
        self.t0 = time.perf_counter()
        self.last = -1e9
        self.line = ""
        self.pending = None          # the latest state not yet shown (for close)

    def format(self, step, sim_time, report) -> str:
        elapsed = time.perf_counter() - self.t0
        done = step - self.start_step
        rate = done / elapsed if elapsed > 0 else 0.0
        if self.end_time is not None:
            advanced = sim_time - self.start_time
            eta = (max(self.end_time - sim_time, 0.0) * elapsed / advanced
                   if advanced > 0 and elapsed > 0 else float("inf"))
            frac = sim_time / self.end_time
            where = f"step {step}  t = {sim_time * 1e3:.4g} / {self.end_time * 1e3:.4g} ms"
        else:
            eta = max(self.total - step, 0) / rate if rate > 0 else float("inf")
            frac = step / self.total
            where = f"step {step}/{self.total}  t = {sim_time * 1e3:.4g} ms"
        frac = min(max(frac, 0.0), 1.0)
        bar = "#" * int(20 * frac) + "-" * (20 - int(20 * frac))
        return (f"{self.label}[{bar}] {where}  {rate:.1f} steps/s  ETA {_clock(eta)}  "
                f"max|v| = {report.max_speed:.3g} m/s  "
                f"max|rho/rho0-1| = {report.max_density_error:.3f}")

    def _at_end(self, step, sim_time) -> bool:
        if self.end_time is not None:
            return sim_time >= self.end_time * (1 - 1e-12)
        return step == self.total

    def update(self, step, sim_time, report, force=False):
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self.last < self.refresh and not self._at_end(step, sim_time):
            self.pending = (step, sim_time, report)
            return
        self.pending = None
        self.last = now
        self.line = self.format(step, sim_time, report)
        if self.tty:
            self.stream.write("\r" + self.line + "\x1b[K")
        else:
            self.stream.write(self.line + "\n")
        self.stream.flush()

    def close(self):
        """Show the last state (a run stopped early, e.g. at equilibrium, has not shown
        it yet) and end the line."""
        if not self.enabled:
            return
        if self.pending is not None:
            self.update(*self.pending, force=True)
        if self.tty and self.line:
            self.stream.write("\n")
            self.stream.flush()
