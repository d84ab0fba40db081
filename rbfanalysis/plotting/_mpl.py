"""matplotlib, imported when the first figure is made: ``import rbfanalysis`` (and every
command that draws nothing) does not pay for it."""

from __future__ import annotations

__all__ = ["new_figure"]


def new_figure(**kwargs):
    """A :class:`matplotlib.figure.Figure` (object API, no pyplot state) made with ``kwargs``.

    Examples
    --------
    >>> new_figure(figsize=(2, 1)).get_size_inches().tolist()
    [2.0, 1.0]
    """
    from matplotlib.figure import Figure

    return Figure(**kwargs)
