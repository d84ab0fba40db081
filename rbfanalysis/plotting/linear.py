"""Figures of the linear analyses (:mod:`rbfanalysis.analysis.linear`,
:mod:`rbfanalysis.analysis.responses`, :mod:`rbfanalysis.analysis.robustness`): poles with the unit
circle, stability maps with the regions the conditions certify, singular values, Bode plots and time
responses (python-control's plots where it has them).

Every function returns a :class:`matplotlib.figure.Figure` built with the object API (no pyplot
state), so it works under the Agg backend; write it with :func:`rbfanalysis.save_figure`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._mpl import new_figure

if TYPE_CHECKING:  # annotations only: matplotlib is imported with the first figure
    from matplotlib.figure import Figure

__all__ = ["plot_poles", "plot_stability_map", "plot_singular_values", "plot_bode",
           "plot_time_responses"]


def _unit_circle(ax):
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="0.6", lw=0.8)
    ax.axhline(0, color="0.85", lw=0.6)
    ax.axvline(0, color="0.85", lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")


def plot_poles(analysis, sweep=None) -> Figure:
    """The cascade poles of a :class:`rbfanalysis.AnalysisResult` (``control.pole_zero_plot``,
    with the unit circle) beside the ones the separate design promises (-k_x, -k_y, -k_v,
    -k_w); with a :class:`rbfanalysis.PoleSweepResult`, a second panel shows the spectral radius
    against the swept quantity, forward and backward.

    Parameters
    ----------
    analysis : AnalysisResult
        The result of :func:`rbfanalysis.analyze`.
    sweep : PoleSweepResult, optional
        The result of :func:`rbfanalysis.pole_sweep`, drawn in a second panel.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fig = rbf.plot_poles(rbf.analyze(rbf.LoopPoint()))
    >>> len(fig.axes)
    1
    """
    import control as ct
    fig = new_figure(figsize=(10, 4.8) if sweep is not None else (5.5, 5),
                     constrained_layout=True)
    axs = fig.subplots(1, 2 if sweep is not None else 1, squeeze=False)[0]
    ax = axs[0]
    op = analysis.loop.op
    # the poles alone: the transmission zeros of the 6 x 9 loop are not what this figure shows
    poles = np.asarray(analysis.poles)
    data = ct.PoleZeroData(poles, np.array([]), dt=op.robot.T0, sysname="cascade")
    lim = max(1.15, 1.05 * float(np.max(np.abs(poles))))
    ct.pole_zero_plot(data, ax=ax, color="tab:red", xlim=(-lim, lim), ylim=(-lim, lim),
                      title="")
    _unit_circle(ax)  # python-control draws its z-plane grid only on axes it creates
    ax.plot(analysis.promised.real, np.zeros(analysis.promised.size), "s", mfc="none",
            ms=10, color="tab:green", label="promised (separate design)")
    h = analysis.heading_pole
    ax.plot([h.real], [h.imag], "o", mfc="none", ms=14, color="tab:blue",
            label="heading (internal dynamics)")
    ax.set_title(f"{op.trajectory.kind}, {op.direction}: spectral radius "
                 f"{analysis.spectral_radius:.4f}")
    ax.legend(loc="lower left", fontsize=8)
    if sweep is not None:
        ax2 = axs[1]
        for direction, style in (("forward", "-"), ("backward", "--")):
            ax2.plot(sweep.values, sweep.spectral_radius[direction], style, label=direction)
        ax2.axhline(1.0, color="k", lw=0.8, ls=":")
        unit = "m" if sweep.parameter == "a" else "m/s"
        ax2.set_xlabel(f"{sweep.parameter} [{unit}]")
        ax2.set_ylabel("spectral radius")
        ax2.set_title(f"poles against {sweep.parameter}")
        ax2.legend(fontsize=8)
    return fig


def plot_stability_map(smap) -> Figure:
    """A :class:`rbfanalysis.StabilityMapResult`: the spectral radius over two gains, the boundary
    (radius 1), and the regions the paper's and the corrected Lyapunov conditions certify.

    Parameters
    ----------
    smap : StabilityMapResult
        The result of :func:`rbfanalysis.stability_map`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fig = rbf.plot_stability_map(rbf.stability_map(rbf.LoopPoint(), n=6))
    >>> len(fig.axes)
    2
    """
    fig = new_figure(figsize=(6.5, 5.2), constrained_layout=True)
    ax = fig.subplots()
    X, Y = np.meshgrid(smap.x_values, smap.y_values)
    rho = np.ma.masked_invalid(smap.spectral_radius)
    from matplotlib.colors import TwoSlopeNorm
    lo = min(0.9, float(np.nanmin(smap.spectral_radius)))
    hi = max(1.1, float(np.nanmax(smap.spectral_radius)))
    mesh = ax.pcolormesh(X, Y, rho, shading="auto", cmap="RdYlGn_r",
                         norm=TwoSlopeNorm(vmin=lo, vcenter=1.0, vmax=hi))
    fig.colorbar(mesh, ax=ax, label="spectral radius")
    if np.nanmin(smap.spectral_radius) < 1 < np.nanmax(smap.spectral_radius):
        ax.contour(X, Y, smap.spectral_radius, levels=[1.0], colors="r", linewidths=2)
    for mask, color, label in ((smap.certified_paper, "w", "paper's conditions"),
                               (smap.certified_derived, "orange", "corrected derivation")):
        if mask.any() and not mask.all():
            ax.contour(X, Y, mask.astype(float), levels=[0.5], colors=color, linestyles="--")
        ax.plot([], [], "--", color=color, label=f"certified: {label}")
    ax.plot([], [], "-", color="r", label="true boundary (radius 1)")
    ax.set_xlabel(f"${smap.x_name}$" + (" (= k_y)" if smap.coupled and smap.x_name == "k_x"
                                         else ""))
    ax.set_ylabel(f"${smap.y_name}$" + (" (k_w in ratio)" if smap.coupled and
                                         smap.y_name == "k_v" else ""))
    ax.legend(loc="upper right", fontsize=7, facecolor="0.8")
    ax.set_title("Stability of the linearized cascade")
    return fig


def plot_singular_values(freq) -> Figure:
    """A :class:`rbfanalysis.FrequencyResponseResult`: singular values from the disturbances to the
    position error (``control.singular_values_plot``), with the H-infinity norm.

    Parameters
    ----------
    freq : FrequencyResponseResult
        The result of :func:`rbfanalysis.loop_frequency_response`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fig = rbf.plot_singular_values(rbf.loop_frequency_response(rbf.LoopPoint()))
    >>> len(fig.axes)
    1
    """
    import control as ct
    fig = new_figure(figsize=(7, 4), constrained_layout=True)
    ax = fig.subplots()
    cplt = ct.singular_values_plot(freq.singular_values_response(), ax=ax, title="")
    for i, line in enumerate(cplt.lines.flat[0]):  # one line per singular value
        line.set_label(f"$\\sigma_{i + 1}$")
    if np.isfinite(freq.hinf_norm):
        ax.axhline(freq.hinf_norm, color="k", ls=":", lw=0.8,
                   label=f"$H_\\infty$ = {freq.hinf_norm:.3g}")
    ax.set_xlabel("$\\omega$ [rad/s]")
    ax.set_ylabel("gain [m per unit disturbance]")
    ax.set_title(f"Disturbances -> position error ($H_2$ = {freq.h2_norm:.3g})")
    ax.legend(fontsize=8)
    return fig


def plot_bode(freq) -> Figure:
    """A :class:`rbfanalysis.FrequencyResponseResult` as python-control's Bode plot
    (``control.bode_plot``): magnitude and phase from each disturbance ``d_rx d_ry d_v d_w``
    to each position error ``rt_x rt_y``.

    Parameters
    ----------
    freq : FrequencyResponseResult
        The result of :func:`rbfanalysis.loop_frequency_response`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fig = rbf.plot_bode(rbf.loop_frequency_response(rbf.LoopPoint()))
    >>> len(fig.axes)
    16
    """
    import control as ct
    ny, nu = freq.magnitude.shape[:2]
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    fig = new_figure(figsize=(12, 8), constrained_layout=True)
    FigureCanvasAgg(fig)  # bode_plot measures its labels: it needs a canvas with a renderer
    axs = fig.subplots(2 * ny, nu, sharex=True, squeeze=False)
    ct.bode_plot(freq.response, ax=axs, title="Disturbances -> position error")
    return fig


def plot_time_responses(resp) -> Figure:
    """A :class:`rbfanalysis.TimeResponseResult`: position error after a unit step of each
    disturbance, and the response to the initial deviation.

    Parameters
    ----------
    resp : TimeResponseResult
        The result of :func:`rbfanalysis.time_responses`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import rbfanalysis as rbf
    >>> fig = rbf.plot_time_responses(rbf.time_responses(rbf.LoopPoint(), duration=2.0))
    >>> len(fig.axes)
    2
    """
    fig = new_figure(figsize=(8, 5.5), constrained_layout=True)
    axs = fig.subplots(2, 1, sharex=True)
    names = ("d_rx", "d_ry", "d_v", "d_w")
    for j, name in enumerate(names):
        dist = np.hypot(resp.step[0, j], resp.step[1, j])
        axs[0].plot(resp.t, dist, label=name)
    axs[0].set_ylabel("|position error| [m]")
    axs[0].set_title("Unit step of each disturbance")
    axs[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    for i, name in enumerate(("rt_x", "rt_y", "e_v", "e_w")):
        axs[1].plot(resp.t, resp.initial[i], label=name)
    axs[1].set_xlabel("t [s]")
    axs[1].set_ylabel("rt [m], e [m/s, rad/s]")
    labels = resp.initial_response.state_labels
    units = {"r_x": "m", "r_y": "m", "psi": "rad", "v": "m/s", "w": "rad/s"}
    dev = ", ".join(f"{name} = {value:.3g} {units.get(name, '')}".rstrip()
                    for name, value in zip(labels, resp.initial_state) if value != 0)
    axs[1].set_title(f"Initial deviation: {dev or 'none'}")
    axs[1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return fig
