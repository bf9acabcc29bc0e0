"""``towerskel score --plot``: the truth and the lattice in three views, misses and extras marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .canvas import figure, save_png
from .views import Views, beam_segments, extent

#: The picture's size in inches (pixels: 100 x these).
SIZE = (14.0, 9.0)
#: extra beams violet: orange is the inferred members' colour in every other output (it was "#ff8c00", the
#: inferred orange within 5 degrees of hue, so an extra beam read as an inferred one)
FOUND, MISSED, MATCHED, EXTRA = "#9a9a9a", "#d62728", "#1f5fd0", "#7b3fc4"
#: the lattice's inferred members (the points do not back them) are drawn dashed, as in the preview
INFERRED_DASHES = (0, (3.0, 2.0))
#: a lattice beam is "extra" when less than this share of its length is near the truth
EXTRA_SHARE = 0.5


def score_marks(truth, lattice, tolerance: float, step: float = 0.01, use_paths: bool = True):
    """(missed, extra): per truth member, True when it is structural and less than 80 % of its length has
    the lattice within ``tolerance``; per lattice beam, True when less than half of its length is within
    ``tolerance`` of the truth (ancillary items included) -- as :func:`~towerskel.core.score.score_lattice`
    measures them."""
    from ..score import COVERED_SHARE, _match, _structural_members

    tcls, structural = _structural_members(truth)
    m = _match(truth, lattice, tcls, structural, step, tolerance, use_paths)
    covered = np.bincount(m.t_member, weights=m.t_w * (m.d_t <= tolerance), minlength=truth.n_edges)
    missed = structural & (covered < COVERED_SHARE * np.maximum(m.t_len, 1e-12))
    near = np.bincount(m.l_edge, weights=m.l_w * (m.d_l <= tolerance), minlength=lattice.n_edges)
    extra = near < EXTRA_SHARE * np.maximum(m.l_edge_len, 1e-12)
    return missed, extra


def write_score_plot(path, truth, lattice, tolerance: float, step: float = 0.01, use_paths: bool = True,
                     title: str = "") -> Path:
    """Truth members found (grey) and missed (red), lattice beams on the truth (blue) and extra (violet), the
    lattice's inferred members dashed."""
    from matplotlib.lines import Line2D

    from ..evidence import inferred_mask

    missed, extra = score_marks(truth, lattice, tolerance, step, use_paths)
    inferred = inferred_mask(lattice) if "origin" in lattice.edge_attrs else np.zeros(lattice.n_edges, dtype=bool)
    fig = figure(*SIZE)
    t_seg, t_beam = beam_segments(truth, paths=False)
    l_seg, l_beam = beam_segments(lattice, paths=use_paths)
    views = Views(fig, *extent(t_seg, l_seg))
    views.segments(t_seg[~missed[t_beam]], FOUND, 3.0, zorder=2, alpha=0.6)
    for sel, colour, width, z in ((~extra, MATCHED, 0.9, 3), (extra, EXTRA, 1.4, 4)):
        views.segments(l_seg[(sel & ~inferred)[l_beam]], colour, width, zorder=z)
        views.segments(l_seg[(sel & inferred)[l_beam]], colour, width, zorder=z, linestyle=INFERRED_DASHES)
    views.segments(t_seg[missed[t_beam]], MISSED, 2.2, zorder=5)
    n_struct = int(np.count_nonzero(_structural(truth)))
    handles = [
        Line2D([], [], color=FOUND, linewidth=3, alpha=0.6,
               label=f"truth: found ({n_struct - missed.sum():,} of {n_struct:,} members) or ancillary"),
        Line2D([], [], color=MISSED, linewidth=2.2, label=f"truth member missed, under 80 % covered ({missed.sum():,})"),
        Line2D([], [], color=MATCHED, linewidth=1.2, label=f"lattice beam on the truth ({(~extra).sum():,})"),
        Line2D([], [], color=EXTRA, linewidth=1.4,
               label=f"extra lattice beam, under half on the truth ({extra.sum():,})"),
    ]
    if inferred.any():
        handles.append(Line2D([], [], color="0.2", linewidth=1.4, linestyle=INFERRED_DASHES,
                              label=f"dashed: lattice beam inferred, the points do not back it ({inferred.sum():,})"))
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=10, frameon=False)
    fig.suptitle(f"{title or 'lattice'} against the truth, tolerance {tolerance * 100:g} cm", fontsize=12)
    return save_png(fig, path)


def _structural(truth) -> np.ndarray:
    from ..score import _structural_members

    return _structural_members(truth)[1]
