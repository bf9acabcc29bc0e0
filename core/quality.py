"""A verdict on a run: is this cloud good enough for a lattice at this resolution?

Measured on what the run made, with no ground truth:

* ``noise_share`` — the share of the points the threshold and the noise
  removal dropped (an estimate of the cloud's noise: scattered points, sky
  blobs, blur fringes);
* ``member_width_m`` and ``spacing_m`` — from the automatic choice, when it ran;
* ``explained_share`` — the share of the raw skeleton's length that lies
  within ``max(2 r, 0.1 m)`` of a clean member: what the clean lattice
  explains of what the skeleton found (the rest is noise the cleaning
  dropped, or structure it could not make straight members of);
* ``largest_part_share`` — the share of the clean lattice's length in its
  largest connected part;
* ``other_share`` — the share of the clean lattice's length that is no leg,
  brace or horizontal (noise kept as members is classed 'other');
* ``isolated_share`` — the share of the points alone in their voxel (no
  occupied neighbour): scattered noise, whether the threshold dropped it or not.

Verdicts: ``ok``; ``unclassified`` (over :data:`OTHER_MAX` of the length
classed 'other': legs or faces not found); ``sparse`` (an airborne-like scan: the lattice outlines the
mast and arms but does not resolve members); ``noisy`` (more than :data:`NOISY_SHARE` of the points
dropped, or under :data:`EXPLAINED_OK` explained: check the result);
``too noisy`` (under :data:`EXPLAINED_MIN` explained: a tangle, not a
lattice); ``too sparse`` (no clean lattice, or one in pieces: the points do
not support members at this resolution).  Each comes with one plain sentence.
"""

from __future__ import annotations

import numpy as np

#: below this share of the skeleton explained by clean members, the result is a tangle
EXPLAINED_MIN = 0.5
#: below this share, or above NOISY_SHARE of the points dropped, the result needs checking
EXPLAINED_OK = 0.75
NOISY_SHARE = 0.3
#: a clean lattice whose largest part holds less than this share of its length is in pieces
PART_MIN = 0.5
#: shares of the clean lattice's length classed 'other' (no leg, brace or horizontal): above OTHER_MAX the
#: structure was not recognised, above OTHER_OK worth a look (poles, arms, antennas and ladders are
#: 'other' on real towers too)
OTHER_MAX = 0.6
OTHER_OK = 0.35
#: points alone in their voxel (no occupied neighbour) above this share: scattered noise the run kept
ISOLATED_OK = 0.1


def _path_samples(lattice, step: float) -> np.ndarray:
    """Points at most ``step`` metres apart along every beam's followed path (vectorized over segments)."""
    paths = [p for p in lattice.edge_paths if len(p) >= 2]
    if not paths:
        return np.zeros((0, 3))
    starts = np.concatenate([p[:-1] for p in paths])
    ends = np.concatenate([p[1:] for p in paths])
    seg = ends - starts
    n = np.maximum(1, np.ceil(np.linalg.norm(seg, axis=1) / step)).astype(np.int64)
    which = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(len(which)) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.concatenate([starts[which] + seg[which] * frac[:, None], ends])


def _lengths(lattice) -> np.ndarray:
    if lattice.n_edges == 0:
        return np.zeros(0)
    return lattice.path_lengths()


def assess(raw, clean, resolution: float, rejected_points: int, points: int, auto_measurements: dict | None = None,
           sparse: bool = False, isolated_points: int | None = None, raw_length: float | None = None) -> dict:
    """The quality figures and verdict of a run (see the module doc). ``clean`` may be None.  ``raw_length``:
    the raw lattice's summed path length when the caller has it (``GraphStats.total_path_length_m``)."""
    from .spatial import cKDTree

    from .components import component_labels

    m = auto_measurements or {}
    q = {"noise_share": round(rejected_points / points, 4) if points else None,
         "isolated_share": round(isolated_points / points, 4) if points and isolated_points is not None else None,
         "member_width_m": m.get("thickness"), "spacing_m": m.get("spacing"),
         "regime": m.get("regime", "sparse" if sparse else "dense")}
    tol = max(2.0 * resolution, 0.1)
    if clean is None:
        q.update({"verdict": "not assessed", "verdict_text": "no clean lattice was asked for"})
        return q
    raw_len = float(_lengths(raw).sum()) if raw_length is None else float(raw_length)
    if clean.n_edges == 0 or raw_len == 0:
        q.update({"explained_share": 0.0, "largest_part_share": 0.0, "verdict": "too sparse",
                  "verdict_text": "too sparse for a lattice at this resolution: the cleaning found no straight members "
                                  "(try a coarser resolution or a lower threshold)"})
        return q
    step = resolution / 2.0
    clean_pts = _path_samples(clean, resolution / 4.0)
    raw_pts = _path_samples(raw, step) + (raw.offset - clean.offset)  # raw local -> clean local
    d, _ = cKDTree(clean_pts).query(raw_pts, distance_upper_bound=tol + resolution / 4.0)
    explained = float((d <= tol).mean()) if len(d) else 0.0
    lab = component_labels(clean.n_nodes, clean.edges)[clean.edges[:, 0]]
    lengths = _lengths(clean)  # once: the parts' shares and the 'other' share
    per_part = np.bincount(lab, weights=lengths)
    largest = float(per_part.max() / per_part.sum()) if per_part.sum() else 0.0
    other = np.array([c in ("other", "") for c in clean.edge_class])
    other_share = float(lengths[other].sum() / lengths.sum()) if lengths.sum() else 0.0
    q.update({"explained_share": round(explained, 4), "largest_part_share": round(largest, 4),
              "other_share": round(other_share, 4), "tolerance_m": round(tol, 4)})
    noisy_points = max(q["noise_share"] or 0.0, q["isolated_share"] or 0.0)
    pct = f"{100 * explained:.0f} %"
    if explained < EXPLAINED_MIN:
        verdict, text = "too noisy", (f"too noisy for a lattice at this resolution: the clean members explain only "
                                      f"{pct} of the skeleton (raise the threshold, or remove noise from the cloud)")
    elif other_share > OTHER_MAX and q["regime"] != "sparse":
        verdict, text = "unclassified", (f"the tower's structure was not recognised: {100 * other_share:.0f} % of the "
                                         "clean lattice's length is no leg, brace or horizontal (legs or faces not "
                                         "found); the members may be right, their classes need checking")
    elif largest < PART_MIN:
        verdict, text = "too sparse", (f"too sparse for a whole lattice at this resolution: the largest connected part "
                                       f"holds {100 * largest:.0f} % of the members' length (try a coarser resolution)")
    elif q["regime"] == "sparse":
        verdict, text = "sparse", (f"sparse scan (point spacing {q['spacing_m'] or 0:.2f} m): the lattice is an outline "
                                   "of the tower's mast and arms, not its individual members; check it")
    elif (explained < EXPLAINED_OK or noisy_points > NOISY_SHARE or other_share > OTHER_OK
          or (q["isolated_share"] or 0) > ISOLATED_OK):
        verdict, text = "noisy", (f"usable but noisy: the clean members explain {pct} of the skeleton, "
                                  f"{100 * (q['noise_share'] or 0):.0f} % of the points were dropped as noise, "
                                  f"{100 * (q['isolated_share'] or 0):.0f} % lie alone in their voxel and "
                                  f"{100 * other_share:.0f} % of the lattice is no leg, brace or horizontal; check it")
    else:
        verdict, text = "ok", (f"ok: the clean members explain {pct} of the skeleton; "
                               f"{100 * (q['noise_share'] or 0):.0f} % of the points were dropped as noise")
    q.update({"verdict": verdict, "verdict_text": text})
    return q


def with_evidence(quality: dict | None, clean) -> dict | None:
    """``quality`` with the clean lattice's evidence (:mod:`towerskel.core.evidence`, ``meta["evidence"]``):
    the measured and inferred members counted apart (``measured_members``, ``inferred_members``,
    ``inferred_by_origin``), the median support and the body coverage, the missed candidates and unbacked
    members counted (:mod:`towerskel.core.evidence_review`), and a sentence saying so appended to the verdict's
    text -- inferred members are never mixed in silently with the measured ones."""
    ev = (clean.meta.get("evidence") if clean is not None else None) or {}
    if quality is None or not ev:
        return quality
    q = dict(quality)
    inferred = {o: n for o, n in ev.get("origins", {}).items() if o != "measured"}
    n_inf, n_all = ev["inferred"]["count"], ev["members"]
    q.update({"measured_members": ev["measured"]["count"], "inferred_members": n_inf,
              "inferred_by_origin": inferred, "inferred_length_m": ev["inferred"]["length_m"],
              "median_support": ev.get("median_support"), "body_coverage": ev.get("body_coverage"),
              "evidence_tolerance_m": ev.get("tolerance_m")})
    bc = ev.get("body_coverage")
    cover = f"; {100 * bc:.0f} % of the lower body's points lie on a member" if bc is not None else ""
    if n_inf:
        why = ", ".join(f"{n} {o}" for o, n in sorted(inferred.items(), key=lambda kv: -kv[1]))
        hand = ", or a modeller added them" if "hand" in inferred else ""
        text = (f"{n_inf} of {n_all} members are inferred ({why}: points within {ev['tolerance_m']:.2f} m along "
                f"less than {100 * ev['measured_share']:.0f} % of their length{hand}), drawn apart (own layer and "
                f"colour): check them{cover}")
    elif n_all == 0:  # nothing drawn: "every member is backed" would be true of no member
        text = f"the lattice has no members for the points to back{cover}"
    else:
        text = f"every member is backed by the points (within {ev['tolerance_m']:.2f} m){cover}"
    from .evidence_review import review_text

    listed = review_text(ev)  # the two lists a modeller checks: missed candidates, unbacked members
    if listed:
        text = f"{text}; {listed}"
        q.update({"missed_candidates": ev["missed"]["count"], "missed_length_m": ev["missed"]["length_m"],
                  "unbacked_members": ev["unbacked"]["count"], "unbacked_length_m": ev["unbacked"]["length_m"]})
    q["evidence_text"] = text
    q["verdict_text"] = f"{q.get('verdict_text', '')}. Evidence: {text}".lstrip(". ")
    return q


def without_appliance_candidates(quality: dict | None, clean, section: dict | None) -> dict | None:
    """``quality`` once the missed candidates along the appliances the inventory ``section`` found are left
    out of the clean lattice's evidence (:func:`towerskel.core.evidence_review.drop_appliance_candidates`):
    its counts and sentence say the rest."""
    from .evidence_review import drop_appliance_candidates, review_text

    ev = (clean.meta.get("evidence") if clean is not None else None) or {}
    if not ev.get("missed") or not section:
        return quality
    before = review_text(ev)
    if not drop_appliance_candidates(clean, section) or quality is None:
        return quality
    after = review_text(ev)
    q = dict(quality)
    for key in ("evidence_text", "verdict_text"):
        if isinstance(q.get(key), str):
            q[key] = q[key].replace(before, after)
    q.update({"missed_candidates": ev["missed"]["count"], "missed_length_m": ev["missed"]["length_m"]})
    return q
