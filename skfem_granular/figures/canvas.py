"""The package's one matplotlib policy: every figure is a
:class:`matplotlib.figure.Figure` with its own Agg canvas, laid out by the
constrained-layout engine (or, for a figure of one axes, fixed margins:
``layout="fixed"``) and written by :func:`save` at :data:`DPI`.

No pyplot and no ``matplotlib.use``: drawing a figure here never touches the
global backend or pyplot's figure manager, so a notebook user's backend stays
as it was, and nothing has to be closed (the figure is freed with its last
reference).  The returned figure still displays in Jupyter
(``display(fig)`` or as a cell's last value) through IPython's figure
formatter, which renders it with its Agg canvas.
"""
from __future__ import annotations

from pathlib import Path

#: Resolution (dots per inch) of every PNG the package writes.  150 rather
#: than 130: three of the six figure modules already wrote at 150 (the
#: dynamic-properties, shear-curve and stress-map figures), and the smallest
#: text drawn (5-7 pt inset ticks and legends of the verification and
#: dynamic-properties figures, the element angles of the stress maps) stays
#: legible at 150 dpi, about 10-15 px per glyph.
DPI = 150

#: Margins (inches) of ``layout="fixed"``: room for the tick labels and an
#: axis label on the left and at the bottom, for a title at the top.  The
#: constrained-layout engine measures every text before it draws (about
#: 60 ms of the 190 ms a one-axes figure takes to draw and write); a figure
#: of one axes with short labels does not need it.
FIXED_MARGINS = dict(left=0.8, right=0.2, bottom=0.55, top=0.4)

#: zlib level of the PNGs (0-9; the pixels are the same at every level).  1
#: rather than Pillow's default 6: about 20 ms less per figure of 960 x 720
#: pixels, for files about 20 % larger.
PNG_COMPRESS_LEVEL = 1


def new_figure(nrows=1, ncols=1, size=(6.4, 4.8), *, squeeze=True, layout="constrained", **subplot_kw):
    """A figure with an Agg canvas and a grid of axes: ``(fig, axes)``.

    nrows, ncols : the grid of axes (``nrows = 0`` gives no axes: ``axes`` is
        an empty list, for figures that add their own).
    size : (width, height) in inches.
    squeeze : as :meth:`matplotlib.figure.Figure.subplots`: one axes is
        returned alone, one row or column as a 1-d array; ``False`` always
        gives a 2-d array.
    layout : the layout engine, ``"constrained"`` (default); ``"fixed"``: no
        engine, the margins :data:`FIXED_MARGINS` (inches) around the axes
        (for one axes with short labels: cheaper to draw); None for
        matplotlib's default subplot parameters.
    subplot_kw : ``sharex``, ``sharey``, ``width_ratios`` and
        ``height_ratios`` go to :meth:`~matplotlib.figure.Figure.subplots`,
        the rest to each axes (e.g. ``projection``).
    """
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if layout not in ("constrained", "fixed", None):
        raise ValueError(f"layout must be 'constrained', 'fixed' or None, got {layout!r}")
    fig = Figure(figsize=tuple(size))
    FigureCanvasAgg(fig)
    if layout == "fixed":
        w, h = fig.get_size_inches()
        m = FIXED_MARGINS
        if m["left"] + m["right"] >= w or m["bottom"] + m["top"] >= h:
            raise ValueError(f"size must exceed the fixed margins {m} (inches), got {tuple(size)}")
        fig.subplots_adjust(left=m["left"] / w, right=1.0 - m["right"] / w,
                            bottom=m["bottom"] / h, top=1.0 - m["top"] / h)
    elif layout is not None:
        fig.set_layout_engine(layout)
    if nrows == 0:
        return fig, []
    share = {k: subplot_kw.pop(k) for k in ("sharex", "sharey", "width_ratios", "height_ratios")
             if k in subplot_kw}
    axes = fig.subplots(nrows, ncols, squeeze=squeeze, subplot_kw=subplot_kw or None, **share)
    return fig, axes


def save(fig, path, dpi=DPI, **savefig_kw) -> Path:
    """Write ``fig`` to ``path`` (parent folders made) at ``dpi``; returns
    ``Path(path)``.  ``savefig_kw`` go to :meth:`~matplotlib.figure.Figure.savefig`
    (e.g. ``bbox_inches="tight"`` to crop to the drawn content); a PNG is
    written at zlib level :data:`PNG_COMPRESS_LEVEL` unless ``pil_kwargs``
    say otherwise."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".png" and savefig_kw.get("format") in (None, "png"):
        savefig_kw["pil_kwargs"] = {"compress_level": PNG_COMPRESS_LEVEL, **(savefig_kw.get("pil_kwargs") or {})}
    fig.savefig(path, dpi=dpi, **savefig_kw)
    return path


def label(ax, xlabel, ylabel, title=None, legend=None, grid=None):
    """Axis labels, an optional title, grid (``grid``: the ``which`` of
    ``ax.grid``, alpha 0.3) and legend (``legend``: its font size, or True)."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title is not None:
        ax.set_title(title)
    if grid is not None:
        ax.grid(True, which=grid, alpha=0.3)
    if legend is True:
        ax.legend()
    elif legend is not None:
        ax.legend(fontsize=legend)
