"""Figures: the paper's Figs. 5-8 from simulation results (matplotlib, headless-safe).

Every function returns a :class:`matplotlib.figure.Figure` built with the object API (no pyplot
state), so it works under the Agg backend; :func:`save_figure` writes a PNG atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .simulate import SimulationResult

__all__ = ["plot_speeds", "plot_positions", "plot_trajectory", "plot_distance_error",
           "save_figure", "paper_figures"]


def _switch_on(ax, res: SimulationResult):
    t_on = res.scenario.t_on
    if res.scenario.controller == "rbf" and t_on > 0:
        ax.axvline(t_on, color="0.5", ls=":", lw=1)


def plot_speeds(res: SimulationResult) -> Figure:
    """Fig. 5: the robot's speeds and the control actions (v_ref after saturation, v_c).

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fig = rbf.plot_speeds(rbf.simulate(rbf.Scenario(duration=2.0)))
    >>> len(fig.axes)
    2
    """
    fig = Figure(figsize=(8, 5.5), constrained_layout=True)
    axs = fig.subplots(2, 1, sharex=True)
    for i, (ax, unit, sym) in enumerate(zip(axs, ("m/s", "rad/s"), ("v", "\\omega"))):
        ax.plot(res.t, res.command[:, i], lw=0.8, label=f"${sym}_{{ref}}$ (command)")
        ax.plot(res.t, res.v_c[:, i], lw=0.8, ls="--", label=f"${sym}^c_{{ref}}$ (kinematic)")
        ax.plot(res.t, res.state[:, 3 + i], lw=1.2, label=f"${sym}$ (robot)")
        ax.set_ylabel(f"[{unit}]")
        ax.legend(loc="upper right", fontsize=8)
        _switch_on(ax, res)
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title("Speeds of the robot and control actions")
    return fig


def plot_positions(res: SimulationResult) -> Figure:
    """Fig. 6: references and positions r_x, r_y against time."""
    fig = Figure(figsize=(8, 5.5), constrained_layout=True)
    axs = fig.subplots(2, 1, sharex=True)
    for i, (ax, name) in enumerate(zip(axs, ("r_x", "r_y"))):
        ax.plot(res.t, res.r_ref[:, i], lw=1.0, ls="--", label=f"${name}$ reference")
        ax.plot(res.t, res.state[:, i], lw=1.0, label=f"${name}$ robot")
        ax.set_ylabel("[m]")
        ax.legend(loc="upper right", fontsize=8)
        _switch_on(ax, res)
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title("References and positions of the robot")
    return fig


def plot_trajectory(res: SimulationResult, without: SimulationResult | None = None) -> Figure:
    """Fig. 7: the reference and actual xy paths, with the compensator switch-on marked."""
    fig = Figure(figsize=(6, 6), constrained_layout=True)
    ax = fig.subplots()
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
    return fig


def plot_distance_error(with_nn: SimulationResult, without_nn: SimulationResult,
                        log: bool = True) -> Figure:
    """Fig. 8: the distance error ``||r_ref - r||`` with and without the compensator."""
    fig = Figure(figsize=(8, 4), constrained_layout=True)
    ax = fig.subplots()
    ax.plot(without_nn.t, without_nn.distance, lw=0.8, label="without compensation")
    ax.plot(with_nn.t, with_nn.distance, lw=0.8, label="with compensation")
    _switch_on(ax, with_nn)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance error [m]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("Distance error without and with the compensation controller")
    return fig


def save_figure(fig: Figure, path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (a temporary file, then a rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, format="png", dpi=120)
    tmp.replace(path)
    return path


def paper_figures(with_nn: SimulationResult, without_nn: SimulationResult, out_dir) -> list:
    """Figs. 5-8 written into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = {
        "fig5_speeds.png": plot_speeds(with_nn),
        "fig6_positions.png": plot_positions(with_nn),
        "fig7_trajectory.png": plot_trajectory(with_nn),
        "fig8_distance_error.png": plot_distance_error(with_nn, without_nn),
    }
    return [str(save_figure(fig, out / name)) for name, fig in figs.items()]
