"""``towerskel inspect`` on the real AHN pylon (``shared/data/ahn_transmission_corridor/pylon_07CZ2_14.laz``):
the figures of a user's trial.

``tests/data/ahn_pylon_07CZ2_14_trial_clean.txt`` is the clean lattice the trial's run made of that cloud
(48643d9: 233 members, 44 of them legs, with the run's evidence): the lattice the trial's report was drawn
from, so its defects stay reproducible whatever the sparse stage makes of the cloud later.  The cloud is read
from the shared folder (the tests skip, saying so, only when it is absent).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

TRIAL_LATTICE = Path(__file__).parent / "data" / "ahn_pylon_07CZ2_14_trial_clean.txt"


def _trial_lattice():
    from towerskel.core.job import _load_raw

    return _load_raw(str(TRIAL_LATTICE))


def _cloud(shared_data):
    from towerskel.core.job import _load_cloud

    return _load_cloud(shared_data / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz", None, None)


def test_the_trial_lattice_has_four_legs():
    """inspect said 3 legs where the run classed 4 (44 leg members): the short pieces of one leg near the
    pylon's peak, grouped with its long track, stand 0.5 m from the axis and made the group's median distance
    read as a pole classed leg (against the legs' radius at the first track's height, not at their own)."""
    from towerskel.core.inspection.legs import find_legs

    lat = _trial_lattice()
    legs = find_legs(lat)
    assert legs.n_legs == 4, (legs.n_legs, legs.reason)
    z_lo, z_hi = legs.span(lat.nodes)
    for i, nid in enumerate(legs.legs):  # every leg runs at least half the pylon's height
        z = lat.nodes[nid, 2]
        assert np.ptp(z) >= 0.5 * (z_hi - z_lo), (i, np.ptp(z), z_hi - z_lo)
    cls = np.array([c or "" for c in lat.edge_class], dtype=object)
    placed = np.concatenate(legs.leg_edges)
    assert len(set(placed.tolist())) == len(placed) and np.all(cls[placed] == "leg")


def test_the_table_takes_the_runs_evidence(shared_data):
    """Members 3 and 5 (legs) were listed 'measured' with 0 support points and confidence 0.000: the
    inspection's 0.25 m tube found none of the sparse cloud's points the run's evidence (its tolerance 0.44 m)
    measured them with.  The table now takes the lattice's evidence -- its points and its origins, one yardstick
    for run, preview, exports and inspect -- and its note counts the measured members with no point of their own."""
    from towerskel.core.inspection import inspect_tower

    lat = _trial_lattice()
    r = inspect_tower(lat, _cloud(shared_data), inventory=False)
    rows = r["members"]["members"]
    for k in (3, 5):
        assert rows[k]["origin"] == "measured", rows[k]
        assert rows[k]["support_points"] >= 1 and rows[k]["confidence"] > 0, rows[k]
    ev = np.asarray(lat.edge_attrs["support_points"])
    o = np.asarray(lat.edge_attrs["origin"], dtype=object)
    assert [row["origin"] for row in rows] == o.tolist()  # the same origins as the run's
    total = r["members"]["totals"][-1]
    assert total["inferred"] == int((o != "measured").sum())
    shared = int(((o == "measured") & (ev == 0)).sum())
    assert shared > 0 and f"{shared} measured member(s) with no point of their own" in r["members"]["note"]


def test_the_elevations_name_the_round_origin_as_the_preview_does(shared_data, monkeypatch):
    """The elevations' axes read '+2.289e5' (matplotlib's offset) where the run's preview writes
    'x (m) − 228,900'."""
    from towerskel.core.inspection import inspect_tower, plots
    from towerskel.core.plots.views import axis_label, extent, frame

    lat = _trial_lattice()
    cloud = _cloud(shared_data)
    r = inspect_tower(lat, cloud, inventory=False)
    figs = []
    monkeypatch.setattr(plots, "_png", lambda fig: figs.append(fig) or b"")
    from towerskel.core.inspection.report_html import inspection_figures

    inspection_figures(r, lat, cloud.xyz_at(lat.offset))
    fig = figs[0]  # the elevations
    # they draw the table's inferred members (the evidence's and those no point backs), as its note counts them
    legend = [t.get_text() for a in fig.axes if a.get_legend() for t in a.get_legend().get_texts()]
    assert f"inferred ({r['members']['totals'][-1]['inferred']})" in legend, legend
    fig.canvas.draw()
    origin = frame(*extent(lat.nodes + lat.offset))[0]
    assert origin[0] == 228900.0 and origin[1] > 0
    views = [a for a in fig.axes if a.get_xlabel()]
    assert len(views) == 2
    assert views[0].get_xlabel() == axis_label(origin, 0) == "x (m) \u2212 228,900"
    assert views[1].get_xlabel().endswith(axis_label(origin, 1)[len("y (m)"):]), views[1].get_xlabel()
    for a in views:
        assert a.xaxis.get_offset_text().get_text() == "" and a.yaxis.get_offset_text().get_text() == ""
        lo, hi = a.get_xlim()
        assert -50 < lo < hi < 100  # metres from the round origin, not 228,9xx


def test_the_base_stays_at_the_legs_foot_when_they_share_no_level():
    """With its four legs found the trial lattice's legs share no level (one leg broken at 14-16 m): the base the
    heights are measured from stays the feet of its leg members, as ``run --appliances`` takes it, not the lowest
    node of the lattice (here an extra member hung 2 m below the feet)."""
    from towerskel.core.inspection import inspect_tower
    from towerskel.core.lattice import Lattice

    lat = _trial_lattice()
    cls = np.array([c or "" for c in lat.edge_class], dtype=object)
    foot = float(lat.nodes[lat.edges[cls == "leg"].ravel(), 2].min())
    below = lat.nodes[int(np.argmin(lat.nodes[:, 2]))] - [0.0, 0.0, 2.0]
    attrs = {k: np.append(np.asarray(v), v[0]) for k, v in lat.edge_attrs.items()}
    low = Lattice(np.vstack([lat.nodes, below]), np.vstack([lat.edges, [[int(np.argmin(lat.nodes[:, 2])),
                                                                        lat.n_nodes]]]),
                  offset=lat.offset, edge_class=list(lat.edge_class) + ["other"], edge_attrs=attrs, meta=lat.meta)
    r = inspect_tower(low, inventory=False)
    assert r["frame"]["legs"] == 4 and r["frame"]["levels"] == 0, r["frame"]
    assert abs(r["frame"]["base_z_m"] - (foot + lat.offset[2])) < 1e-9, (r["frame"]["base_z_m"], foot)
