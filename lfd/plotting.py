"""The one place for the look of every lfd figure: a headless pyplot with lfd's style, and saving.

Every figure is written twice: the PNG the report embeds (at ``DPI``, 200 dots per inch) and a
vector PDF beside it with the same stem, for a paper.  Colours come from the Okabe-Ito palette,
which stays distinguishable with the common colour-vision deficiencies; the named roles below
(``OUTCOME``, ``ESTIMATE``, ...) keep one meaning per colour across all figures.  Units are written
in square brackets after the quantity: ``p_x [mm]``.
"""

from __future__ import annotations

import io
import logging
import warnings
from pathlib import Path

from lfd.safe_io import atomic_write

DPI = 200
VECTOR_SUFFIX = ".pdf"

# Okabe & Ito (2008), "Color Universal Design": black first, then the seven hues.
OKABE_ITO = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky_blue": "#56B4E9",
    "bluish_green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish_purple": "#CC79A7",
}
# the order lines take when a figure does not name a colour (yellow is last: weak on white)
CYCLE = [
    OKABE_ITO[k]
    for k in ("blue", "orange", "bluish_green", "vermillion", "reddish_purple", "sky_blue", "yellow", "black")
]
GREY = "#8C8C8C"  # demonstrations and other context drawn behind the result
SUCCESS = OKABE_ITO["blue"]
FAILURE = OKABE_ITO["vermillion"]
ESTIMATE = OKABE_ITO["blue"]
TRUTH = OKABE_ITO["black"]
LIMIT = OKABE_ITO["vermillion"]
FILLED = OKABE_ITO["orange"]
INVALID = OKABE_ITO["vermillion"]
MEASURED = OKABE_ITO["sky_blue"]

STYLE = {
    "axes.prop_cycle": None,  # set in pyplot(): needs matplotlib's cycler
    "figure.dpi": 100,
    "savefig.dpi": DPI,
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.framealpha": 0.9,
    "pdf.fonttype": 42,  # TrueType in the PDF: editable text, accepted by journals
    "image.cmap": "viridis",
}


def pyplot():
    """matplotlib.pyplot on the Agg backend with lfd's style: figures are files, no display is needed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from cycler import cycler

    plt.rcParams.update({**STYLE, "axes.prop_cycle": cycler(color=CYCLE)})
    logging.getLogger("fontTools").setLevel(logging.WARNING)  # font subsetting for the PDF logs every step at INFO
    return plt


def vector_twin(path: str | Path) -> Path:
    """The vector copy written beside the PNG ``path`` (same stem)."""
    return Path(path).with_suffix(VECTOR_SUFFIX)


def legend_below(ax_or_fig, handles=None, ncol: int = 4, **kw):
    """A legend under the axes, below its x label (or under the whole figure: ``layout="constrained"``
    makes room for it), never over the data."""
    import matplotlib.figure

    if handles is None:
        handles, labels = (
            ax_or_fig.axes[0] if isinstance(ax_or_fig, matplotlib.figure.Figure) else ax_or_fig
        ).get_legend_handles_labels()
    else:
        labels = [h.get_label() for h in handles]
    if isinstance(ax_or_fig, matplotlib.figure.Figure):
        return ax_or_fig.legend(handles, labels, loc="outside lower center", ncol=ncol, **kw)
    return ax_or_fig.legend(
        handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.28), ncol=ncol, borderaxespad=0.0, **kw
    )


def save_figure(fig, path: str | Path, dpi: int = DPI, fit: bool = True) -> Path:
    """Write ``fig`` as PNG at ``path`` (at least ``DPI``) and as PDF beside it, then close it.

    The bounding box is fitted to everything drawn (titles, legends below the axes), so nothing is
    clipped; figures made with ``layout="constrained"`` keep their layout, others get tight_layout.
    ``fit=False`` keeps the figure's own size (a picture that fills it, pixel for pixel).
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    if fit and fig.get_layout_engine() is None:
        with warnings.catch_warnings():  # a figure of bare images (add_axes) has nothing to lay out
            warnings.simplefilter("ignore", UserWarning)
            fig.tight_layout()
    # no creation date in the PDF: the same figure gives the same bytes
    # into memory, then renamed into place: a planted symlink at the name is replaced, never written through
    for p, kw in ((path, {"dpi": max(dpi, DPI)}), (vector_twin(path), {"metadata": {"CreationDate": None}})):
        buf = io.BytesIO()
        fig.savefig(
            buf,
            format=p.suffix.lstrip(".") or "png",
            **({"bbox_inches": "tight", "pad_inches": 0.05} if fit else {}),
            **kw,
        )
        atomic_write(p, buf.getvalue())
    plt.close(fig)
    return path
