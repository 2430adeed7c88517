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
    def __init__(self, total_steps: int, *, enabled=True, start_step=0, stream=None,
                 refresh=0.25, log_interval=10.0):
        self.total = max(int(total_steps), 1)
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.refresh = refresh if self.tty else log_interval
        self.start_step = start_step
        self.t0 = time.perf_counter()
        self.last = -1e9
        self.line = ""

    def format(self, step, sim_time, report) -> str:
        elapsed = time.perf_counter() - self.t0
        done = step - self.start_step
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - step) / rate if rate > 0 else float("inf")
        frac = min(step / self.total, 1.0)
        bar = "#" * int(20 * frac) + "-" * (20 - int(20 * frac))
        return (f"[{bar}] step {step}/{self.total}  t = {sim_time * 1e3:.4g} ms  "
                f"{rate:.1f} steps/s  ETA {_clock(eta)}  max|v| = {report.max_speed:.3g} m/s  "
                f"max|rho/rho0-1| = {report.max_density_error:.3f}")

    def update(self, step, sim_time, report, force=False):
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self.last < self.refresh and step < self.total:
            return
        self.last = now
        self.line = self.format(step, sim_time, report)
        if self.tty:
            self.stream.write("\r" + self.line + "\x1b[K")
        else:
            self.stream.write(self.line + "\n")
        self.stream.flush()

    def close(self):
        if self.enabled and self.tty and self.line:
            self.stream.write("\n")
            self.stream.flush()
