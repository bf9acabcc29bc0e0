"""The sparse mode: the structure of a lattice pylon fitted to an airborne scan's points.

When the automatic parameter choice finds the cloud sparse (the point
spacing above 4 cm, or above half the member width it measures: no member is
sampled across its width, see :mod:`towerskel.core.autoparams`), thinning
voxels gives an outline of the mast, not its members.  The job
(:func:`towerskel.core.job.run_job`) then makes the clean lattice with
:func:`structure_clean`: the tower's structure fitted to the points
(:func:`.fit.fit_structure`) -- four legs with a knee, the body's faces
between them, arms as horizontal trusses where the horizontal extent jumps,
the peak; horizontals, diagonals and plan braces only where the points
support them, the other face panels listed as unresolved; wires
(conductors, earth wires, insulator strings) recognised, kept out of the
members and reported as attachment points.  A cloud that is not a
four-legged pylon keeps the voxel lattice (its meta says why).

:mod:`.targets` measures a lattice the way the sparse mode is judged (legs,
arm spans, distance to the points, members along wires, one piece,
classes), with or without a generated pylon's truth.
"""

from __future__ import annotations

import time

import numpy as np

from .fit import NotAPylon, StructureFit, fit_structure
from .params import SparseParams

__all__ = ["NotAPylon", "SparseParams", "StructureFit", "choice_words", "fit_structure", "structure_clean",
           "structure_quality"]

#: the lattice's ``meta["stage"]`` when the structure fit made it
STAGE = "structure fit"
#: fewer points than this are not traced (no lattice of members comes of them)
MIN_TRACE_POINTS = 100
#: the structure fit's label of the points of conductors and earth wires (:class:`.fit.StructureFit`)
WIRE_LABEL = 1


def structure_clean(cloud, voxel_clean, raw, measurements: dict, params: SparseParams | None = None,
                    points_out: dict | None = None):
    """The clean lattice of a sparse cloud: of the members traced in its points, the pylon's structure
    fitted to them and the voxels' clean lattice (``voxel_clean``), the one the points back best
    (:mod:`.choice`); ``meta["lattice_choice"]`` says what was compared.  The voxel lattice is first bridged
    along the ``raw`` graph wherever its cleaning split what the raw graph held together
    (:func:`.connect.keep_connected`); when the cloud is no pylon, ``meta["structure_fit"]`` says why.
    ``measurements``: the automatic choice's (its regime evidence goes into the report; the point spacing is
    measured again on the points fitted, which may be a class of the cloud's).  ``points_out``: a dict that
    receives the points the candidates were judged on (``xyz``, local to ``cloud``; ``spacing``), for the
    evidence to be measured on the same points."""
    from ..clean.trace import trace_clean_params, trace_members, traced_lattice
    from ..evidence import evidence_tolerance
    from .choice import choose, framed_needed
    from ..autoparams import measure_spacing
    from .fit import fitted_mask

    t0 = time.perf_counter()
    p = (params or SparseParams()).check()
    candidates, notes = {}, {}
    wire_points = None
    try:
        fit = fit_structure(cloud, None, params)
        candidates["structure"] = fit.lattice
        fit.lattice.meta["structure"]["chosen_because"] = measurements.get("regime_evidence")
        wire_points = fit.labels == WIRE_LABEL  # the fit's conductors and earth wires: no members of the tower
    except NotAPylon as exc:
        notes["structure"] = f"not a pylon: {exc}"
    mask, which = fitted_mask(cloud, p, exclude=wire_points)
    pts = trace_pts = cloud.xyz[mask]
    spacing = measure_spacing(pts) if len(pts) >= 2 else 0.0
    if points_out is not None:
        points_out.update(xyz=pts, spacing=float(spacing), which=which)
    if voxel_clean is not None and voxel_clean.n_edges:
        from .connect import keep_connected

        r = float(voxel_clean.meta.get("resolution") or measurements.get("resolution") or 0.5)
        voxel_clean, bridges = keep_connected(voxel_clean, raw, tol=max(2.0 * r, 0.5))
        voxel_clean.meta["bridges"] = bridges
        candidates["voxel"] = voxel_clean
    tol = evidence_tolerance(spacing if spacing > 0 else measurements.get("spacing", 0.2), measurements.get("noise"))
    wires = {}
    trace = None
    if len(pts) >= MIN_TRACE_POINTS and spacing > 0:
        from .framed import framed_lattice
        from .wire_members import drop_wire_members

        angle = _arms_angle(pts, candidates.get("structure"), p)
        trace = trace_members(pts, spacing)
        body = candidates.get("structure")  # its legs give the body's section
        candidates["traced"], wires["traced"] = drop_wire_members(
            traced_lattice(pts, cloud.offset, spacing, trace=trace), angle, body)
        traced_structure = candidates["traced"]  # as traced: where the structure stands, for the framed legs
        candidates["traced"] = _traced_as_judged(candidates["traced"], raw, trace_pts, trace.tol, spacing)
        explained = float((trace.point_member >= 0).mean()) if len(pts) else 0.0
        if body is not None and framed_needed(explained, candidates["traced"],  # the fit's frame added: a sparse
                                              float(body.meta["structure"]["body"]["height_m"])):  # scan, no legs
            candidates["framed"], wires["framed"] = drop_wire_members(
                framed_lattice(trace, candidates["structure"], trace_pts, cloud.offset, tol,
                               trace_clean_params(trace, spacing), structure=traced_structure), angle, body)
        elif body is not None:
            notes["framed"] = "not made: the traced members explain the points and have four legs"
        if "voxel" in candidates:
            candidates["voxel"], wires["voxel"] = drop_wire_members(candidates["voxel"], angle, body)
    if not candidates:
        return voxel_clean
    sampled_along = False  # a scan sampling its members along their length, showing more than the fitted pylon
    if "framed" in candidates:
        from ..evidence import cloud_coverage
        from .inferred import samples_along

        fit_cov = cloud_coverage(candidates["structure"], pts, tol)["coverage"] if "structure" in candidates else None
        sampled_along = samples_along(spacing, tol, fit_cov)
    if "framed" in candidates:  # what the raw graph held together stays together (as bridges), and the braces
        from .framed import braces_shown  # (on a UAV scan its joints fitted and the free braces too)

        lat = _kept_together(candidates["framed"], raw)
        candidates["framed"] = braces_shown(lat, trace_pts, trace.tol, spacing, sampled_along)
    body = None
    if "structure" in candidates:
        b = candidates["structure"].meta["structure"]["body"]
        body = float(b["height_m"])
    best, figures = choose(candidates, pts, tol, body)
    from .unbacked import split_unbacked

    from .inferred import needed_inferred, samples_along

    fitted = figures.get("structure", {}).get("coverage")  # the share of the points the fitted pylon explains
    lat = candidates[best]
    if trace is not None and samples_along(spacing, tol, fitted):
        # the braces its unexplained points show plainly, traced again on the chosen lattice as it now stands
        # (joints fitted, braces between them found: lines that met nothing before land now); on the voxel
        # lattice, chosen where no pylon is fitted, the only time
        from .free_lines import trace_free_braces

        lat, lat.meta["free_braces_chosen"] = trace_free_braces(lat, trace_pts, trace.tol, spacing)
    if best in ("traced", "framed") and samples_along(spacing, tol, fitted):  # members made apart along one steel
        from .overlaps import cut_overlaps, merge_twins

        lat, cut = cut_overlaps(lat, trace.tol)
        lat.meta["overlaps_cut"] = cut
        lat, lat.meta["members_drawn_twice"] = merge_twins(lat, trace.tol)
    along = trace is not None and samples_along(spacing, tol, fitted)
    # a hole the trace follows a line across (its far gap between two points) is the scan's sampling there
    hole = max(0.0, trace.params.far_gap - 2.0 * tol) if along else 0.0
    lat, unbacked = split_unbacked(lat, pts, tol, hole)  # what the points do not show: members of its own
    lat.meta["unbacked_stretches"] = unbacked
    if samples_along(spacing, tol, fitted):  # the points show more than a template: of the stretches no point
        lat, _ = needed_inferred(lat, pts, tol, STRAY_SHARE)  # shows, only what the structure needs
        if along:  # the pieces of a straight member no third member meets any more: one member
            from .straight import join_straight

            lat, lat.meta["unbacked_stretches"]["joints_dissolved"] = join_straight(lat, pts, tol, hole)
        if lat.meta.get("inferred_needed", {}).get("left_out"):
            from .choice import candidate_figures  # the chosen candidate's figures: those of the lattice drawn

            chosen = figures[best]  # as chosen: its score and four legs then; as drawn: its figures now
            figures[best] = dict(candidate_figures(lat, pts, tol, body), score_chosen_by=chosen["score"])
            if "four_legs" in chosen:
                figures[best].update(four_legs_when_chosen=chosen["four_legs"], legs_when_chosen=chosen["legs"])
    if not samples_along(spacing, tol, fitted):
        # an airborne scan's lattice tied into one structure (:mod:`.tie`); a scan sampling its members along
        # their length (UAV) has its ends carried on to their joints by member_true, and ties cost it precision
        from .tie import tie_structure

        lat, _ = tie_structure(lat, tol, pts)
    from ..clean.classify import classify_lattice

    lat = classify_lattice(lat, pts)  # its classes from its legs again: the braces added since, the arms
    if "structure" in notes:
        lat.meta["structure_fit"] = f"not used: {notes['structure'][len('not a pylon: '):]}"
    if voxel_clean is not None and "resolution" in voxel_clean.meta:
        lat.meta.setdefault("resolution", voxel_clean.meta["resolution"])
    lat.meta["lattice_choice"] = {
        "chosen": best, "points": which, "points_measured": int(len(pts)), "spacing_m": round(float(spacing), 4),
        "cloud_spacing_m": None if measurements.get("spacing") is None else round(float(measurements["spacing"]), 4),
        "tolerance_m": round(float(tol), 4), "candidates": figures, "not_made": notes,
        "wire_members_left_out": wires.get(best),
        "rule": "the highest harmonic mean of support (the share of a candidate's length with a point within the "
                "tolerance) and coverage (the share of the points within the tolerance of one of its members)",
        "seconds": round(time.perf_counter() - t0, 3)}
    return lat


def _kept_together(lat, raw):
    """``lat`` bridged wherever the ``raw`` graph held together what it splits (:func:`.connect.keep_connected`),
    its stray parts dropped (:func:`drop_stray_parts`)."""
    from .connect import keep_connected

    r = float(lat.meta.get("resolution") or 0.5)
    lat, bridges = keep_connected(lat, raw, tol=max(2.0 * r, 0.5))
    lat, dropped = drop_stray_parts(lat)
    lat.meta.update({"bridges": bridges, "stray_parts_dropped": dropped})
    return lat


def _traced_as_judged(lat, raw, pts, line_tol: float, spacing: float):
    """The traced lattice as the choice judges it: kept together (:func:`_kept_together`), its joints where its
    members' points put them and the braces they show (:func:`member_true`)."""
    return member_true(_kept_together(lat, raw), pts, line_tol, spacing)


def member_true(lat, pts, line_tol: float, spacing: float):
    """A traced lattice made truer to its points (``pts``, its local coordinates; ``line_tol`` the trace's
    tolerance): its joints moved to where its members' own points put them (:func:`.joints_fit.fit_joints`),
    its members' free ends carried on along their lines to the joint they head for (:func:`.backed.extend_ends`),
    the braces traced in the points no member explains and carried to the lattice at both ends, or at one when
    the points show them plainly (:func:`.free_lines.trace_free_braces`: a joint where one meets a member
    between its joints), the braces
    the points show between its joints added (:func:`.backed.find_braces`: X crossings split at a joint), the
    joints fitted again with them; ``meta["member_true"]`` says what changed."""
    from .backed import extend_ends, find_braces
    from .free_lines import trace_free_braces
    from .joints_fit import fit_joints

    if lat is None or lat.n_edges == 0 or not (line_tol > 0 and spacing > 0):
        return lat
    lat, moved = fit_joints(lat, pts, line_tol)
    lat, extended = extend_ends(lat, pts, line_tol, spacing)
    lat, traced_free = trace_free_braces(lat, pts, line_tol, spacing)
    lat, found = find_braces(lat, pts, line_tol, spacing)
    lat, moved_again = fit_joints(lat, pts, line_tol)
    lat.meta["member_true"] = {"joints_moved": int(moved), "joints_moved_again": int(moved_again),
                               "braces_found": found, "ends_extended": extended, "free_braces": traced_free,
                               "tolerance_m": round(float(line_tol), 4)}
    return lat


#: parts of a lattice holding less than this share of its length, joined to the rest by nothing in the raw
#: graph, are fragments (a stray insulator, a piece of a bush): dropped
STRAY_SHARE = 0.02


def drop_stray_parts(lat, share: float = STRAY_SHARE):
    """``lat`` without the connected parts holding less than ``share`` of its length (and how many went)."""
    from ..components import component_labels

    if lat is None or lat.n_edges == 0:
        return lat, 0
    lab = component_labels(lat.n_nodes, lat.edges)[lat.edges[:, 0]]
    per = np.bincount(lab, weights=lat.edge_lengths())
    small = per < share * per.sum()
    if not small.any():
        return lat, 0
    return lat.select_edges(~small[lab]), int(small.sum())


def _arms_angle(pts, fit, p: SparseParams) -> float:
    """The plan angle of the pylon's arms (radians): the structure fit's, else the frame's (:mod:`.frame`)."""
    import math

    if fit is not None:
        return math.radians(fit.meta["structure"]["frame"]["arms_azimuth_deg"])
    from .frame import pylon_frame

    return pylon_frame(pts, p.slice_height, p.ground_band)[0].angle


#: what each candidate of :mod:`.choice` is, in words
CANDIDATE_WORDS = {
    "framed": "the members traced in the points, with the fitted pylon's legs and arms where the points left them out",
    "traced": "the members traced in the points",
    "structure": "the pylon's structure fitted to the points",
    "voxel": "the clean lattice of the voxels' skeleton",
}


def choice_words(ch: dict) -> str:
    """Why the candidate ``ch["chosen"]`` was chosen (``ch``: a lattice's ``meta["lattice_choice"]``): the
    scores of the candidates compared, then those left out of the choice with their scores and why (a
    pylon's lattice has its four legs: a higher-scoring candidate without them was never compared).  A chosen
    lattice changed after the choice (members the points do not back left out, :mod:`.inferred`) is judged by
    its figures when chosen (``score_chosen_by``, ``four_legs_when_chosen``): it was compared, whatever its
    legs are as drawn; both scores are said when they differ, and its support and coverage are those drawn."""
    cands = ch["candidates"]
    chosen = ch["chosen"]

    def four_legs(n, f):
        return f.get("four_legs_when_chosen", f.get("four_legs")) if n == chosen else f.get("four_legs")

    def score(n, f):
        return f.get("score_chosen_by", f["score"]) if n == chosen else f["score"]

    def said(n, f):
        s = f"{n} {score(n, f):.2f}"
        if n == chosen and f"{score(n, f):.2f}" != f"{f['score']:.2f}":
            s += f" when chosen ({f['score']:.2f} as drawn)"
        return s

    legless = [n for n, f in cands.items() if four_legs(n, f) is False]
    if not (legless and any(four_legs(n, f) for n, f in cands.items())):
        legless = []
    ranked = sorted(cands.items(), key=lambda kv: -score(*kv))
    compared = ", ".join(said(n, f) for n, f in ranked if n not in legless)
    f = cands[chosen]
    drawn = " as drawn" if "score_chosen_by" in f else ""
    text = (f"the points back it best of the lattices {'with four legs' if legless else 'compared'} ({compared}: "
            f"the harmonic mean of support -- {100 * f['support']:.0f} % of its length{drawn} has points within "
            f"{ch['tolerance_m']:.2f} m -- and coverage -- {100 * f['coverage']:.0f} % of the points lie on a "
            f"member)")
    if legless:
        out = ", ".join(said(n, f) for n, f in ranked if n in legless)
        text += f"; not compared, no four legs (a pylon's lattice has them): {out}"
    if f.get("four_legs_when_chosen") and f.get("four_legs") is False:
        text += (f"; as drawn its shortest leg runs {f['legs']:.2f} of the body, {f['legs_when_chosen']:.2f} when "
                 f"chosen (the members left out after the choice cut its legs)")
    return text


def _spacing_on(ch: dict | None) -> str:
    """Which points the sentence's spacing is measured on (``ch``: a lattice's ``meta["lattice_choice"]``), and
    the whole cloud's (the parameters') beside it when the two differ."""
    if not ch or not ch.get("points_measured"):
        return ""
    text = f" on the {ch['points_measured']:,} points the lattices were judged on"
    whole = ch.get("cloud_spacing_m")
    if whole is not None and f"{whole:.2f}" != f"{ch['spacing_m']:.2f}":
        text += f"; {whole:.2f} m on all the cloud's points, as the parameters say"
    return text


def _count(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless ``n`` is 1 ("1 member", "21 members")."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def structure_quality(quality: dict, clean) -> dict:
    """The run's quality (:func:`towerskel.core.quality.assess`) told for a sparse cloud's lattice: which
    candidate was chosen and why (:mod:`.choice`), and for a structure-fitted lattice what the fit found."""
    if clean is None or not quality or ("lattice_choice" not in clean.meta and clean.meta.get("stage") != STAGE):
        return quality
    q = dict(quality)
    q["verdict"] = "sparse"
    ch = clean.meta.get("lattice_choice")
    spacing = ch["spacing_m"] if ch else clean.meta["structure"]["spacing_m"]
    text = f"sparse scan (point spacing {spacing:.2f} m{_spacing_on(ch)}): "
    if ch:
        q["method"] = ch["chosen"]
        text += f"{CANDIDATE_WORDS[ch['chosen']]}: " + choice_words(ch)
        need = clean.meta.get("inferred_needed") or {}
        if need.get("left_out"):
            beside = need.get("beside_left_out") or 0
            text += (f"; {_count(need['left_out'], 'member')} the points do not back left out ({need['left_out_m']:.0f} m: the "
                     f"structure does not need them{f', {beside} of them drawn beside a member the points back' if beside else ''}"
                     f"; kept inferred: {need['kept_line_gaps']} where a line goes on "
                     f"through a gap, {need['kept_to_joints']} carrying a member on to a joint, {need['kept_links']} "
                     f"holding parts together)")
        wires = ch.get("wire_members_left_out") or {}
        if wires.get("members"):
            text += f"; {_count(wires['members'], 'member')} along wires and insulator strings left out"
    else:
        q["method"] = STAGE
    if clean.meta.get("stage") == STAGE:
        r = clean.meta["structure"]
        arms = ", ".join(f"{a['height_m']:.1f}" for a in r["arm_levels"]) or "none"
        panels = r["panel_bracing"]
        resolved = sum(v for k, v in panels.items() if k != "unresolved")
        total = sum(panels.values())
        text += ("" if ch is None else "; ") + (
            f"the tower's structure was fitted to the points: "
            f"4 legs over {r['body']['height_m']:.1f} m (knee at {r['body']['knee_m']:.1f} m), "
            f"{len(r['arm_levels'])} arm level(s) at {arms} m, bracing resolved in {resolved} of {total} face panels "
            f"(the rest unresolved), {len(r['attachments'])} wire attachment point(s), "
            f"{r['wire_points']} wire points left out; members run between the points, check them")
    q["verdict_text"] = text
    return q
