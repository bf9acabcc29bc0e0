"""The figure every picture is drawn on, the class colours, and writing it as PNG."""

from __future__ import annotations

from pathlib import Path

from ..atomic_write import atomic_output
from ..errors import TowerSkelError
from ..palette import CLASS_SWATCHES

MISSING = ("pictures need matplotlib, which is not installed: pip install 'towerskel[plots]' "
           "(or pip install matplotlib), or leave them out with --no-plots")

#: Dots per inch of every picture: a figure of w x h inches is (100 w) x (100 h) pixels.
DPI = 100

#: Member class -> colour (hex sRGB), the palette's (:mod:`towerskel.core.palette`) that the DXF layers, Blender
#: and the IFC take too (leg red, diagonal blue, horizontal green, plan magenta, other teal; unclassified charcoal).
CLASS_COLOURS = {cls: s.srgb for cls, s in CLASS_SWATCHES.items()}
#: The thinned cloud under the lattice.
CLOUD_COLOUR = "#b8b8b8"


def have_matplotlib() -> bool:
    """Whether matplotlib is installed (found, not imported: importing it takes 0.1-0.3 s, which
    a job spends beside its first stages, see :data:`MODULES`; a broken install is reported by :func:`figure`)."""
    import importlib.util

    try:
        return importlib.util.find_spec("matplotlib") is not None
    except (ImportError, ValueError):
        return False


def require_matplotlib() -> None:
    """Raise the one-line error (before any work) when matplotlib is missing."""
    if not have_matplotlib():
        raise TowerSkelError(MISSING)


#: the modules :func:`figure` imports, for a job to load beside its first stages
#: (:func:`towerskel.core.preload.preload`)
MODULES = ("matplotlib.figure", "matplotlib.backends.backend_agg")


def figure(width: float, height: float, layout: str | None = "constrained"):
    """A matplotlib Figure of ``width`` x ``height`` inches on the Agg canvas (no pyplot, no window).

    ``layout``: matplotlib's layout engine; None: the caller places the axes itself (the constrained
    layout measures every text's box on each draw: most of a picture's time)."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise TowerSkelError(MISSING) from None
    fig = Figure(figsize=(width, height), dpi=DPI, layout=layout)
    FigureCanvasAgg(fig)
    return fig


#: zlib level of the PNG files: 1 writes a picture of a tower 4-5 x faster than the default 6, for a
#: file about a third larger
PNG_COMPRESS_LEVEL = 1


def save_png(fig, path) -> Path:
    """Write ``fig`` to ``path`` as PNG, all at once or not at all. Returns the path."""
    path = Path(path)
    with atomic_output(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return path
