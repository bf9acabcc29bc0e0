"""The comparison's elevations are labelled in real-world coordinates less a round origin (the run's preview's
rule; they read 'x (m) + 499996', the lattice's offset, beside local ticks), heights in metres, and the
appliances' change marks named in the legend."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from towerskel.core.compare import report_html
from towerskel.core.survey import plots


def test_elevations_name_a_round_origin_heights_and_the_appliance_marks(monkeypatch):
    offset = np.array([499996.3, 5800012.7, 41.0])
    rows = [{"state": "matched", "change": "", "from": offset + [0, 0, 0], "to": offset + [0, 0, 10]},
            {"state": "matched", "change": "bent", "from": offset + [2, 0, 0], "to": offset + [2, 2, 10]}]
    app = [{"change": "moved", "earlier_centre": offset + [1, 1, 8], "later_centre": offset + [1, 1, 8.3]}]
    cmp = SimpleNamespace(members=SimpleNamespace(rows=rows), offset=offset, appliances={"rows": app},
                          report={})  # the report's surveys name no CRS: the views' titles say +y / -x
    pts = np.random.default_rng(0).uniform([0, 0, 0], [2, 2, 10], (2000, 3))
    figures = []
    monkeypatch.setattr(plots, "_png", lambda fig: figures.append(fig) or b"png")
    assert report_html.elevations(cmp, pts, pts) == b"png"
    axes = figures[0].axes
    assert [ax.get_xlabel() for ax in axes] == ["x (m) \u2212 499,900", "y (m) \u2212 5,800,000"] * 2
    assert axes[0].get_ylabel() == "z (m)"
    assert [ax.get_title() for ax in axes[:2]] == ["earlier: looking +y", "earlier: looking -x"]
    ax = axes[0]
    ax.figure.canvas.draw()
    shown = [float(t.get_text()) for t in ax.get_xticklabels() if t.get_text()]
    local = ax.get_xticks()[: len(shown)]
    assert np.allclose(np.array(shown) - local[: len(shown)], 96.3, atol=1e-6)  # local + 499996.3 - 499900
    heights = [float(t.get_text()) for t in ax.get_yticklabels() if t.get_text()]
    assert np.allclose(np.array(heights) - ax.get_yticks()[: len(heights)], 41.0)  # real heights, not local
    legend = [t.get_text() for t in axes[1].get_legend().get_texts()]
    assert "appliance changed (its change's colour)" in legend and "bent" in legend
