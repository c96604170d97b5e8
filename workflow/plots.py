"""Figures of one run. Each function takes ``ax=None`` and returns the Axes."""

from __future__ import annotations

import numpy as np


def _axes(ax, figsize=(6.4, 4.2)):
    if ax is not None:
        return ax
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt.figure(figsize=figsize, layout="constrained").add_subplot()


def snapshots(times, velocity, scene, ax=None, count: int = 5):
    """Fig. 1 style: grain velocity against depth at a few of the snapshot
    ``times`` (S,); ``velocity`` is (S, N)."""
    ax = _axes(ax)
    n = len(times)
    depth = np.arange(1, velocity.shape[1] + 1)
    for k in np.unique(np.linspace(0, n - 1, min(count, n)).round().astype(int)) if n else []:
        ax.plot(depth, velocity[k], lw=0.8, label=f"t = {times[k]:.3g}")
    ax.set_xlabel("depth h (grains from the top)")
    ax.set_ylabel("grain velocity v (program units, + down)")
    ax.set_title(f"p = {scene.p:g}, v_i = {scene.v_impulse:g}, N = {scene.grains}")
    if n:
        ax.legend(fontsize="small", frameon=False, loc="upper right")
    return ax


def peaks(pk, fitted: dict, scene, ax=None):
    """Fig. 2 style: leading peaks of velocity and displacement against depth,
    log-log, with the fitted power laws over their fit ranges."""
    ax = _axes(ax)
    h = pk.depth
    for values, key, label, marker in ((pk.v_peak, "velocity", "leading velocity peak", "o"),
                                       (pk.a_peak, "displacement", "leading displacement peak", "s")):
        ok = np.isfinite(values) & (values > 0)
        line, = ax.loglog(h[ok], values[ok], marker, ms=3.5, mfc="none", label=label)
        f = fitted.get(key)
        if f:
            x = np.geomspace(*f["fit_range"], 50)
            ax.loglog(x, f["prefactor"] * x ** f["exponent"], "-", color=line.get_color(), lw=1,
                      label=f"fit: h^({f['exponent']:.4f} ± {f['stderr']:.4f})")
    ax.set_xlabel("depth h (grains)")
    ax.set_ylabel("peak (program units)")
    ax.set_title(f"p = {scene.p:g}, v_i = {scene.v_impulse:g}")
    ax.legend(fontsize="small", frameon=False, loc="upper right")
    return ax


def warm_up():
    """Draw a tiny figure once: the first draw loads fonts and the renderer."""
    ax = _axes(None, figsize=(1, 1))
    ax.loglog([1, 2], [1, 2], "o", label="x")
    ax.set_xlabel("h")
    ax.legend()
    ax.figure.canvas.draw()
    import matplotlib.pyplot as plt
    plt.close(ax.figure)


def save(ax, path):
    """Write the Axes' figure to ``path`` and close it."""
    import matplotlib.pyplot as plt
    fig = ax.figure
    fig.savefig(path, dpi=110)
    plt.close(fig)
