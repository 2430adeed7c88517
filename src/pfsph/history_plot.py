"""Quick-look PNG of a measured history (``pfsph measure OUT --history --png F``).

Panels against time (ms), from the rows of :func:`pfsph.measure.snapshot.measure_history`:

(a) the contact angles theta_x, theta_z (Eq. 20) and, on a rough surface,
(b) the wet fraction phi of the depressions under the contact area, overall and in
    the rings around the droplet's centre (where the pits fill first),
(c) when measured with ``pressure``: the liquid's slab pressure h .. 2h above the
    roughness tops by ring, with Eq. 30's p_c drawn when it is given (``critical``,
    Pa) and shifted by ``pressure_offset`` (the intercept of the free-droplet virial
    fit, which a liquid at rest also reads: see :func:`pfsph.measure.slab_pressure`).

Built on matplotlib's Agg canvas (no display, no pyplot state) and written atomically.
"""
from __future__ import annotations

import io
import math

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .io.atomic import atomic_write_bytes
from .measure.wetting import RINGS


def _series(rows, name):
    return [math.nan if r.get(name) is None else r[name] for r in rows]


def plot_history(rows: list[dict], png_path, *, title: str = "", critical: float | None = None,
                 pressure_offset: float = 0.0) -> list[str]:
    """Draw ``rows`` to ``png_path``; returns the panel names drawn."""
    if not rows:
        raise ValueError("no rows to plot")
    t = [r["time"] * 1e3 for r in rows]
    panels = ["angles"]
    if any(r.get("wet_fraction") is not None for r in rows):
        panels.append("wet fraction")
    if any(r.get("slab_pressure") is not None for r in rows):
        panels.append("slab pressure")
    fig = Figure(figsize=(6.4, 2.4 * len(panels) + 0.6), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    ax = axes[0]
    ax.plot(t, _series(rows, "theta_x"), label=r"$\theta_x$")
    ax.plot(t, _series(rows, "theta_z"), label=r"$\theta_z$", ls="--")
    ax.set_ylabel("contact angle (deg)")
    ax.legend(loc="best", fontsize=8)
    colours = ["C3", "C1", "C2", "C0", "C4", "C5"]
    if "wet fraction" in panels:
        ax = axes[panels.index("wet fraction")]
        ax.plot(t, _series(rows, "wet_fraction"), color="k", lw=2, label="all")
        for i in range(1, RINGS + 1):
            ax.plot(t, _series(rows, f"wet_fraction_ring{i}"), color=colours[(i - 1) % 6],
                    label=f"ring {i}")
        ax.axhspan(0.25, 0.75, color="0.9", zorder=0)
        ax.set_ylim(-0.02, 1.02)
        ax.set_ylabel(r"wet fraction $\varphi$")
        ax.legend(loc="best", fontsize=8, ncol=3)
    if "slab pressure" in panels:
        ax = axes[panels.index("slab pressure")]
        ax.plot(t, _series(rows, "slab_pressure"), color="k", lw=2, label="contact area")
        for i in range(1, RINGS + 1):
            ax.plot(t, _series(rows, f"slab_pressure_ring{i}"), color=colours[(i - 1) % 6],
                    label=f"ring {i}", lw=1)
        if critical is not None:
            ax.axhline(critical + pressure_offset, color="k", ls=":",
                       label=r"$p_c$" + (f" + {pressure_offset:.0f} Pa" if pressure_offset else ""))
        ax.set_ylabel("slab pressure (Pa)")
        ax.legend(loc="lower right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("t (ms)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    atomic_write_bytes(png_path, buffer.getvalue())
    return panels
