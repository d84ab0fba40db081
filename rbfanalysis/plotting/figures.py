"""Figures: the paper's Figs. 5-8 from simulation results, the Pareto front of the synthesis and
the comparison of controllers (matplotlib, headless-safe; the linear analyses' figures are in
:mod:`rbfanalysis.plotting.linear`).

Every function returns a :class:`matplotlib.figure.Figure` built with the object API (no pyplot
state), so it works under the Agg backend; :func:`save_figure` writes a PNG atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._files import write_atomic
from ..control.controllers import LEARNING_KINDS
from ._mpl import new_figure

if TYPE_CHECKING:  # the results are later in the pipeline: annotations only, no import at run time
    from matplotlib.figure import Figure  # (matplotlib itself comes with the first figure)
    from ..simulation.simulate import SimulationResult

__all__ = ["plot_speeds", "plot_positions", "plot_trajectory", "plot_distance_error",
           "save_figure", "paper_figures", "pareto_figure", "plot_run"]


def _switch_on(ax, res: SimulationResult):
    t_on = res.scenario.t_on
    if res.scenario.controller in LEARNING_KINDS and t_on > 0:
        ax.axvline(t_on, color="0.5", ls=":", lw=1)


def _startup_end(res: SimulationResult) -> float:
    """The end of the start-up, s: the last sample where the kinematic command (7) asks for more
    than the robot's limits, plus a second; 0 when it never does or the start-up fills half of
    the run (then nothing is clipped)."""
    limits = np.array([res.scenario.robot.v_max, res.scenario.robot.w_max])
    beyond = np.flatnonzero(np.any(np.abs(res.v_c) > limits, axis=1))
    if beyond.size == 0:
        return 0.0
    end = res.t[beyond[-1]] + 1.0
    return end if end < 0.5 * res.t[-1] else 0.0


def _clip_startup(ax, t, series, t_end: float, unit: str):
    """Limit the y axis to the range of ``series`` after ``t_end`` (the start-up's spikes would
    flatten the steady state into a line) and say what is cut off."""
    after = t >= t_end
    lo = min(float(np.min(y[after])) for y in series.values())
    hi = max(float(np.max(y[after])) for y in series.values())
    pad = 0.2 * (hi - lo) if hi > lo else 0.1 * max(abs(hi), 1e-3)
    lo, hi = lo - pad, hi + pad
    cut = [f"{name} {float(y[np.argmax(np.abs(y))]):.3g} {unit}" for name, y in series.items()
           if np.max(y) > hi or np.min(y) < lo]
    if cut:
        ax.set_ylim(lo, hi)
        ax.text(0.01, 0.97, f"start-up (t < {t_end:.0f} s) clipped; peaks: " + ", ".join(cut),
                transform=ax.transAxes, va="top", fontsize=7, color="0.3")


def _draw_speeds(axs, res: SimulationResult):
    t_end = _startup_end(res)
    for i, (ax, unit, sym) in enumerate(zip(axs, ("m/s", "rad/s"), ("v", "\\omega"))):
        curves = ((f"${sym}_{{ref}}$", res.command[:, i], "command", dict(lw=0.8)),
                  (f"${sym}^c_{{ref}}$", res.v_c[:, i], "kinematic", dict(lw=0.8, ls="--")),
                  (f"${sym}$", res.state[:, 3 + i], "robot", dict(lw=1.2)))
        for name, y, what, style in curves:
            ax.plot(res.t, y, label=f"{name} ({what})", **style)
        series = {name: y for name, y, _, _ in curves}
        ax.set_ylabel(f"[{unit}]")
        if t_end > 0:
            _clip_startup(ax, res.t, series, t_end, unit)
        # beside the axes: inside, it covers the curves
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        _switch_on(ax, res)
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title("Speeds of the robot and control actions")


def plot_speeds(res: SimulationResult) -> Figure:
    """Fig. 5: the robot's speeds and the control actions (v_ref after saturation, v_c).

    Parameters
    ----------
    res : SimulationResult
        The run (:func:`rbfanalysis.simulate`).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fig = rbf.plot_speeds(rbf.simulate(rbf.Scenario(duration=2.0)))
    >>> len(fig.axes)
    2
    """
    fig = new_figure(figsize=(8, 5.5), constrained_layout=True)
    _draw_speeds(fig.subplots(2, 1, sharex=True), res)
    return fig


def _draw_positions(axs, res: SimulationResult):
    for i, (ax, name) in enumerate(zip(axs, ("r_x", "r_y"))):
        ax.plot(res.t, res.r_ref[:, i], lw=1.0, ls="--", label=f"${name}$ reference")
        ax.plot(res.t, res.state[:, i], lw=1.0, label=f"${name}$ robot")
        ax.set_ylabel("[m]")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        _switch_on(ax, res)
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title("References and positions of the robot")


def plot_positions(res: SimulationResult) -> Figure:
    """Fig. 6: references and positions r_x, r_y against time.

    Parameters
    ----------
    res : SimulationResult
        The run (:func:`rbfanalysis.simulate`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(figsize=(8, 5.5), constrained_layout=True)
    _draw_positions(fig.subplots(2, 1, sharex=True), res)
    return fig


def _draw_trajectory(ax, res: SimulationResult, without: SimulationResult | None):
    ax.plot(res.r_ref[:, 0], res.r_ref[:, 1], "k--", lw=1.0, label="reference")
    t_on = res.scenario.t_on
    before = res.t < t_on
    ax.plot(res.state[before, 0], res.state[before, 1], lw=1.0, label="robot, without NN")
    ax.plot(res.state[~before, 0], res.state[~before, 1], lw=1.0, label="robot, with NN")
    if (~before).any() and before.any():
        k = int(np.argmax(~before))
        ax.plot(*res.state[k, :2], "ro", ms=6, label=f"NN switched on ({t_on:g} s)")
    if without is not None:
        ax.plot(without.state[:, 0], without.state[:, 1], lw=0.6, alpha=0.6,
                label="run without NN")
    ax.set_aspect("equal")
    ax.set_xlabel("$r_x$ [m]")
    ax.set_ylabel("$r_y$ [m]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("Reference and actual trajectory")


def plot_trajectory(res: SimulationResult, without: SimulationResult | None = None) -> Figure:
    """Fig. 7: the reference and actual xy paths, with the compensator switch-on marked.

    Parameters
    ----------
    res : SimulationResult
        The run (:func:`rbfanalysis.simulate`).
    without : SimulationResult, optional
        The same run without the compensator, drawn beside it.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(figsize=(6, 6), constrained_layout=True)
    _draw_trajectory(fig.subplots(), res, without)
    return fig


def _draw_distance(ax, with_nn: SimulationResult, without_nn: SimulationResult | None,
                   log: bool):
    if without_nn is not None:
        ax.plot(without_nn.t, without_nn.distance, lw=0.8, label="without compensation")
    ax.plot(with_nn.t, with_nn.distance, lw=0.8,
            label="with compensation" if without_nn is not None else "this run")
    _switch_on(ax, with_nn)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance error [m]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("Distance error without and with the compensation controller"
                 if without_nn is not None else "Distance error")


def plot_distance_error(with_nn: SimulationResult, without_nn: SimulationResult,
                        log: bool = True) -> Figure:
    """Fig. 8: the distance error ``||r_ref - r||`` with and without the compensator.

    Parameters
    ----------
    with_nn : SimulationResult
        The run with the compensator.
    without_nn : SimulationResult or None
        The same run without it (None draws ``with_nn`` alone).
    log : bool
        Logarithmic error axis.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(figsize=(8, 4), constrained_layout=True)
    _draw_distance(fig.subplots(), with_nn, without_nn, log)
    return fig


def plot_run(res: SimulationResult, without: SimulationResult | None = None) -> Figure:
    """The paper's figures for one run on one page: speeds and commands (Fig. 5), positions
    (Fig. 6), the path (Fig. 7) and the distance error (Fig. 8, beside the run ``without``
    the compensator when given). :meth:`rbfanalysis.SimulationResult.plot` draws it.

    Parameters
    ----------
    res : SimulationResult
        The run (:func:`rbfanalysis.simulate`).
    without : SimulationResult, optional
        The same run without the compensator, for Fig. 8.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fig = rbf.plot_run(rbf.simulate(rbf.Scenario(duration=2.0)))
    >>> len(fig.axes)
    6
    """
    fig = new_figure(figsize=(13, 9), constrained_layout=True)
    grid = fig.add_gridspec(4, 2, width_ratios=(1.4, 1))
    speeds = [fig.add_subplot(grid[0, 0])]
    speeds.append(fig.add_subplot(grid[1, 0], sharex=speeds[0]))
    positions = [fig.add_subplot(grid[2, 0], sharex=speeds[0])]
    positions.append(fig.add_subplot(grid[3, 0], sharex=speeds[0]))
    _draw_speeds(speeds, res)
    _draw_positions(positions, res)
    _draw_trajectory(fig.add_subplot(grid[0:2, 1]), res, None)
    ax = fig.add_subplot(grid[2:4, 1])
    _draw_distance(ax, res, without, log=True)
    ax.set_title("Distance error (Fig. 8)")
    return fig


def save_figure(fig: Figure, path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (a temporary file, then a rename).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or pathlib.Path
        The PNG file to write (its folder must exist).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=120), binary=True)


def paper_figures(with_nn: SimulationResult, without_nn: SimulationResult, out_dir) -> list:
    """Figs. 5-8 written into ``out_dir``; returns the paths.

    Parameters
    ----------
    with_nn, without_nn : SimulationResult
        The runs with and without the compensator (:func:`rbfanalysis.reproduce`).
    out_dir : str or pathlib.Path
        The folder (created when missing).

    Returns
    -------
    list of pathlib.Path
        The PNG files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = {
        "fig5_speeds.png": plot_speeds(with_nn),
        "fig6_positions.png": plot_positions(with_nn),
        "fig7_trajectory.png": plot_trajectory(with_nn),
        "fig8_distance_error.png": plot_distance_error(with_nn, without_nn),
    }
    return [str(save_figure(fig, out / name)) for name, fig in figs.items()]


def pareto_figure(front) -> Figure:
    """The trade-off of :func:`rbfanalysis.pareto_front`: learning rate eta against the smallest
    certified ultimate bound on the position error.

    Parameters
    ----------
    front : ParetoFrontResult
        The result of :func:`rbfanalysis.pareto_front`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fig = rbf.pareto_figure(rbf.pareto_front(n_points=3))
    >>> fig.axes[0].get_xlabel()[:13]
    'learning rate'
    """
    fig = new_figure(figsize=(6, 4))
    ax = fig.add_subplot()
    ok = np.asarray(front.feasible, dtype=bool)
    ax.plot(front.eta[ok], 1e3 * front.position_bound[ok], "o-", label="certified designs")
    target = 1e3 * front.spec.position_bound_target
    if ok.any() and target > 3 * np.nanmax(1e3 * front.position_bound[ok]):
        # far above the front: a line there would flatten the curve; say it instead
        ax.text(0.02, 0.95, f"target: {target:g} mm", transform=ax.transAxes, va="top",
                fontsize=8)
    else:
        ax.axhline(target, color="k", ls="--", lw=0.8, label="target")
    ax.set_xlabel(r"learning rate $\eta$ (= $k_v/\Omega_1$, eq. 46)")
    ax.set_ylabel(r"ultimate bound on $\|\tilde h\|$ (54), mm")
    ax.set_title(f"Pareto front ({front.spec.conditions} conditions)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


# --- the comparison of controllers (rbfanalysis.compare) ---------------------------------------

__all__ += ["plot_compare_traces", "plot_compare_bars", "compare_figures"]


def plot_compare_traces(traces, log: bool = True) -> Figure:
    """Distance error of one run of every controller, one panel per reference and disturbance
    set (the result of :func:`rbfanalysis.compare_traces`); on the log scale errors below 1 nm
    are drawn at 1 nm.

    Parameters
    ----------
    traces : dict
        The result of :func:`rbfanalysis.compare_traces`.
    log : bool
        Logarithmic error axis.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> cmp = rbf.compare(["inverse_dynamics", "rbf"], ["circle"], ["friction"], runs=1,
    ...                   duration=20.0, compile=False)
    >>> fig = rbf.plot_compare_traces(rbf.compare_traces(cmp))
    >>> len(fig.axes)
    1
    """
    refs = list(dict.fromkeys(r for r, _ in traces))
    dists = list(dict.fromkeys(d for _, d in traces))
    # small panels with large type: a 3 x 4 grid stays readable at a page's width (~800 px)
    fig = new_figure(figsize=(2.4 * len(dists) + 0.6, 2.0 * len(refs) + 0.8),
                     constrained_layout=True)
    axs = fig.subplots(len(refs), len(dists), squeeze=False, sharex=True)
    for i, ref in enumerate(refs):
        for j, dist in enumerate(dists):
            ax = axs[i, j]
            for name, res in traces[(ref, dist)].items():
                ax.plot(res.t, np.maximum(res.distance, 1e-9) if log else res.distance, lw=0.7,
                        label=name)
                t_on = res.scenario.t_on
            ax.axvline(t_on, color="0.5", ls=":", lw=1)
            if log:
                ax.set_yscale("log")
            ax.set_title(f"{ref}, {dist}", fontsize=10)
            ax.tick_params(labelsize=9)
            if j == 0:
                ax.set_ylabel("distance error [m]", fontsize=10)
            if i == len(refs) - 1:
                ax.set_xlabel("t [s]", fontsize=10)
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncol=len(labels), fontsize=10)
    return fig


def plot_compare_bars(comparison, indices=("iae", "ise", "energy", "saturated_fraction"),
                      log: bool = True) -> Figure:
    """Grouped bars of the indices of a :class:`rbfanalysis.ComparisonResult`: one row per index,
    one column per reference, one group per disturbance set, one bar per controller (the mean over
    the runs; whiskers from the smallest to the largest run).

    Parameters
    ----------
    comparison : ComparisonResult
        The result of :func:`rbfanalysis.compare`.
    indices : sequence of str
        The indices drawn, one row each.
    log : bool
        Logarithmic index axis.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> cmp = rbf.compare(["inverse_dynamics", "rbf"], ["circle"], ["friction"], runs=2,
    ...                   duration=20.0, compile=False)
    >>> len(rbf.plot_compare_bars(cmp, indices=("iae",)).axes)
    1
    """
    ctrls, refs, dists = comparison.controllers, comparison.references, comparison.disturbances
    # small panels with large type: a 4 x 3 grid stays readable at a page's width (~800 px)
    fig = new_figure(figsize=(2.7 * len(refs) + 0.6, 2.3 * len(indices) + 0.8),
                     constrained_layout=True)
    axs = fig.subplots(len(indices), len(refs), squeeze=False)
    width = 0.8 / len(ctrls)
    x = np.arange(len(dists))
    for i, index in enumerate(indices):
        for j, ref in enumerate(refs):
            ax = axs[i, j]
            for c, ctrl in enumerate(ctrls):
                st = [comparison.stats(ctrl, ref, d, index) for d in dists]
                mean = np.array([s["mean"] if s else np.nan for s in st])
                lo = np.array([s["min"] if s else np.nan for s in st])
                hi = np.array([s["max"] if s else np.nan for s in st])
                pos = x - 0.4 + (c + 0.5) * width
                ax.bar(pos, mean, width, label=ctrl)
                # whiskers from the smallest to the largest run (rounding can put the mean a hair
                # outside them when all runs agree)
                yerr = [np.maximum(mean - lo, 0.0), np.maximum(hi - mean, 0.0)]
                ax.errorbar(pos, mean, yerr=yerr, fmt="none", ecolor="k",
                            elinewidth=0.6, capsize=1.5)
            if log:
                ax.set_yscale("log")
            ax.set_xticks(x, dists, fontsize=9, rotation=30, ha="right")
            ax.tick_params(axis="y", labelsize=9)
            ax.set_title(f"{index}, {ref}", fontsize=10)
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncol=min(len(ctrls), 3),
               fontsize=10)
    return fig


def compare_figures(comparison, traces, out_dir) -> list:
    """The comparison's figures written into ``out_dir`` (the error traces and the grouped bars
    of the indices); returns the paths.

    Parameters
    ----------
    comparison : ComparisonResult
        The result of :func:`rbfanalysis.compare`.
    traces : dict
        The result of :func:`rbfanalysis.compare_traces`.
    out_dir : str or pathlib.Path
        The folder (created when missing).

    Returns
    -------
    list of pathlib.Path
        The PNG files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = {"compare_traces.png": plot_compare_traces(traces),
            "compare_indices.png": plot_compare_bars(comparison)}
    return [str(save_figure(fig, out / name)) for name, fig in figs.items()]
