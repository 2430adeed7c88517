"""The progress line of long runs (pfsph.progress): its ETA and its log cadence when the
adaptive time step makes a run take more steps than estimated at the start."""
import io
from types import SimpleNamespace

from pfsph.progress import Progress

REPORT = SimpleNamespace(max_speed=0.1, max_density_error=0.01)


def _log(**kw):
    stream = io.StringIO()          # not a terminal: one line per log interval
    return stream, Progress(100, stream=stream, log_interval=1e9, **kw)


def test_adaptive_run_past_its_step_estimate_keeps_a_sane_eta_and_does_not_flood_the_log():
    stream, bar = _log(end_time=1e-3)
    bar.update(1, 1e-5, REPORT)                      # the first state is always shown
    for step in range(2, 300):                       # 3x the estimated steps, t < end
        bar.update(step, step * 2e-6, REPORT)
    assert stream.getvalue().count("\n") == 1
    line = bar.format(250, 0.5e-3, REPORT)
    assert "ETA -" not in line and "t = 0.5 / 1 ms" in line
    assert line.startswith("[##########----------]")   # half the simulated time
    bar.update(301, 1e-3, REPORT)                    # the end time: always shown
    assert stream.getvalue().count("\n") == 2
    assert "ETA 00:00" in stream.getvalue().splitlines()[-1]


def test_fixed_step_run_shows_its_last_step_once_and_an_early_stop_on_close():
    stream, bar = _log()
    for step in range(1, 101):
        bar.update(step, step * 1e-6, REPORT)
    assert stream.getvalue().count("\n") == 2        # the first and the last step
    assert "step 100/100" in stream.getvalue().splitlines()[-1]

    stream, bar = _log(end_time=1e-3)
    for step in range(1, 40):                        # stopped at equilibrium, t < end
        bar.update(step, step * 1e-6, REPORT)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2 and "step 39 " in lines[-1]
