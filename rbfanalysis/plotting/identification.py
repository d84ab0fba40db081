"""Figures of an identification of model (2) (:func:`rbfanalysis.identify`): the measured
velocities against the free-run prediction and the baselines on the held-out part, the
residuals, and the delay scan.

Every function returns a :class:`matplotlib.figure.Figure` built with the object API (no pyplot
state), so it works under the Agg backend; write it with :func:`rbfanalysis.save_figure`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ._mpl import new_figure

if TYPE_CHECKING:  # the result drawn (no import at run time, as the stage's other figures)
    from matplotlib.figure import Figure
    from ..identification.result import IdentificationResult

__all__ = ["plot_identification", "plot_delay_scan", "identification_figures"]

_CHANNELS = (("v", "v [m/s]"), ("w", "w [rad/s]"))


def _held_out(result):
    s = result.series
    mask = np.zeros(s["tau"].size, dtype=bool)
    mask[s["scored"]] = True
    return s, mask


def plot_identification(result: IdentificationResult) -> Figure:
    """Measured against predicted on the held-out part (top: v and w with the model's free run
    and the two baselines; bottom: the model's residuals), gaps left blank.

    Parameters
    ----------
    result : IdentificationResult
        The result of :func:`rbfanalysis.identify`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> res = rbf.identify(rbf.synthetic_log(rbf.PIONEER_2DX, duration=60.0, seed=2))
    >>> len(rbf.plot_identification(res).axes)
    4
    """
    s, mask = _held_out(result)
    t = s["tau"]
    fig = new_figure(figsize=(11, 7), constrained_layout=True)
    axs = fig.subplots(2, 2, sharex=True, height_ratios=(2, 1))
    r2, base = result.free_run_r2, result.baselines
    for j, (ch, label) in enumerate(_CHANNELS):
        ax, axr = axs[0, j], axs[1, j]

        def shown(series):
            return np.where(mask, series[:, j], np.nan)
        ax.plot(t, shown(s["measured"]), color="0.2", lw=1.0, label="measured")
        ax.plot(t, shown(s["model"]), color="C0", lw=1.0,
                label=f"model (2), free run: R² {r2[ch]:.3f}")
        ax.plot(t, shown(s["first_order"]), color="C2", lw=0.8, ls="--",
                label=f"first order: R² {base['first_order'][ch]:.3f}")
        ax.plot(t, shown(s["kinematic"]), color="C3", lw=0.8, ls=":",
                label=f"kinematic (command, delayed): R² {base['kinematic'][ch]:.3f}")
        ax.set_ylabel(label)
        ax.set_title(f"{ch}: held-out part, delay {result.delay_steps} samples")
        ax.legend(fontsize=8, loc="best")
        axr.plot(t, shown(s["measured"]) - shown(s["model"]), color="C0", lw=0.8)
        axr.axhline(0, color="0.6", lw=0.6)
        axr.set_ylabel(f"residual {label}")
        axr.set_xlabel("t [s] from the start of the log")
    return fig


def plot_delay_scan(result: IdentificationResult) -> Figure:
    """The delay scan: per delay, the equation error's R^2 of each channel on the training part
    (the chosen delay marked, the delays whose fit has a non-positive inertia hollow).

    Parameters
    ----------
    result : IdentificationResult
        The result of :func:`rbfanalysis.identify`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> res = rbf.identify(rbf.synthetic_log(rbf.PIONEER_2DX, duration=60.0, seed=2))
    >>> len(rbf.plot_delay_scan(res).axes)
    1
    """
    scan = result.delay_scan
    d = np.array([row["delay"] for row in scan])
    ok = np.array([row["admissible"] for row in scan])
    fig = new_figure(figsize=(6.5, 4.2), constrained_layout=True)
    ax = fig.subplots()
    for key, color, name in (("r2_v", "C0", "v channel"), ("r2_w", "C1", "w channel")):
        y = np.clip([row[key] for row in scan], -1.0, 1.0)
        ax.plot(d, y, color=color, lw=0.8)
        ax.plot(d[ok], y[ok], "o", color=color, label=name)
        ax.plot(d[~ok], y[~ok], "o", mfc="none", color=color)
    ax.axvline(result.delay_steps, color="0.4", ls="--", lw=0.8,
               label=f"chosen: {result.delay_steps} samples")
    ax.set_xlabel(f"command delay [samples of {result.settings.T0:g} s]")
    ax.set_ylabel("R² of the equation error (clipped at -1)")
    ax.set_title("delay scan (hollow: theta1 or theta2 <= 0)")
    ax.legend(fontsize=8)
    return fig


def identification_figures(result: IdentificationResult, out_dir) -> list:
    """The identification's figures written into ``out_dir``: ``identification.png``
    (:func:`plot_identification`) and ``delay_scan.png`` (:func:`plot_delay_scan`).

    Parameters
    ----------
    result : IdentificationResult
        The result of :func:`rbfanalysis.identify`.
    out_dir : str or pathlib.Path
        The folder (created when missing).

    Returns
    -------
    list of pathlib.Path
    """
    from .figures import save_figure
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [save_figure(plot_identification(result), out / "identification.png"),
            save_figure(plot_delay_scan(result), out / "delay_scan.png")]
