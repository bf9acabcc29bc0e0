#!/usr/bin/env python3
"""Member-true lattices on scanned pylons: the default path against the truth and against the cloud alone.

    .venv/bin/python scripts/benchmark_pylons.py                      # UAV: every family x seeds 0-2; airborne; AHN
    .venv/bin/python scripts/benchmark_pylons.py --quick              # UAV: 4 families x seed 0; airborne seed 0; AHN
    .venv/bin/python scripts/benchmark_pylons.py --families cathead portal --seeds 3 4 --scans uav
    .venv/bin/python scripts/benchmark_pylons.py --voxel              # also `-r 0.3 -t 1 --clean` on each cloud
    .venv/bin/python scripts/benchmark_pylons.py --real --seeds 0 1 2 3 4 --held-out 3 4 --scans uav
                                      # the "<family>+real" variants (as scanned 500 kV towers look) beside
                                      # (--angles: also with angle sections)
    .venv/bin/python scripts/benchmark_pylons.py --heavy --by-path --families wineglass cathead double delta \
        --seeds 0 1 2 3 4 --held-out 3 4 --scans uav
                                      # the "<family>+heavy" variants alone (the +real ones with a heavy body
                                      # and built-up legs: the framed path chosen as on real towers), figures
                                      # by chosen path with the cloud's judge against the truth's

Every cloud is what a delivery's pylon class holds (class 15: the pylon, a few metres of wire and the
insulator strings labelled with it), run through the one job (``run_job``, as ``towerskel run CLOUD
--clean`` with no other flag).  Per run:

* against the generator's truth (``towerskel.core.score``, at ``--tol``, 0.2 m by default): ``rec``
  (structural truth length within tol of the lattice), ``prec`` (lattice length within tol of a truth
  member), ``joints`` (true joints with a lattice node within tol), ``seen`` -- the share of the truth's
  length in members the scan shows along 70 % of theirs (what a lattice drawn from the cloud can reach) --
  and ``rec seen``, the recall over those members only (UAV scans);
* from the cloud alone (``towerskel.core.evidence``, the run's own tolerance): ``sup`` the median
  member support, ``sup70`` the share of members supported along >= 70 % of their length, ``body`` the body
  coverage (points of the lower half within the tolerance of a member), ``unsup`` the members drawn as
  measured whose support is under 70 % (the target: none), ``inf`` the inferred members, ``far`` the share
  of the measured members' length with no point within the tolerance (the target: 3 % at most),
  ``legs seen`` the legs the scan saw (a point within 0.6 m of the leg in half of its 0.5 m height bins
  at least), ``legs0.2`` the least share of those bins where the nearest point lies within 0.2 m of the
  leg (the target: 0.8 at least, every leg on a well-seen face through its points), ``truth legs0.2`` the
  same for the true legs (the nearest point in a bin may be a brace's end: the scan's own limit);
* by class, against the truth (UAV scans): ``rec leg`` / ``rec diag`` / ``rec hor`` / ``rec plan`` / ``rec arm``
  the recall of the truth members of that class (the arms' trusses and beams counted too), ``pieces`` the
  lattice pieces per truth member, ``inv`` the lattice members with less than half their length within tol
  of a truth member (``inv by cls``: per lattice class, leg/diagonal/horizontal/plan/other), ``inv leg`` those
  of them whose middle lies within 0.5 m of a truth leg (short invented pieces on the legs), ``dups``
  near-duplicate pairs (within 1 m, parallel to 6 degrees, one's middle within 0.15 m of the other);
  and with the cloud as the yardstick, as on a real tower (tolerance 0.25 m): ``inv cloud`` the members
  with less than half their length within 0.25 m of a point, ``unexpl`` the share of the points farther
  than 0.25 m from every member;
* ``judge`` (by class): the lattice members invented by both judges / by the cloud only (a true member the
  points do not back) / by the truth only (a false member on points); ``--by-path`` sums them per scan kind
  and chosen path, tuned and held-out seeds apart, into the cloud judge's precision and recall against the
  truth, beside the medians of the truth and cloud-yardstick figures of the group;
* ``chose``: the candidate the sparse path chose; with ``--candidates`` every candidate's recall / precision
  (the structure fit's were the default's before the lattice choice); with ``--unclassified`` each UAV scan
  also whole, without its classes (ground, trees, every wire: what an unprocessed delivery holds).

The summary gives the median and worst of each figure per scan kind (and, with ``--held-out``, apart for
the seeds named there: seeds no constant was tuned on), and the rank correlation of the
cloud-only figures with the truth figures (a user can compute only the former on a real scan).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from towerskel.core.cloud import PointCloud
from towerskel.core.evidence import MEASURED_SHARE
from towerskel.core.job import JobSpec, run_job
from towerskel.core.pipeline import PipelineParams
from towerskel.core.score import score_lattice

ROOT = Path(__file__).resolve().parent.parent
AHN = ROOT.parent / "shared" / "data" / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz"
PYLON_CLASS = 15
#: a truth member is seen when the scan's own points show it along this share of its length
SEEN_SHARE = 0.7


def _pylon_class(cloud: PointCloud) -> PointCloud:
    keep = cloud.classification == PYLON_CLASS
    return PointCloud(cloud.xyz[keep], offset=cloud.offset, classification=cloud.classification[keep],
                      source=cloud.source)


def _cloud_figures(lat, cloud: PointCloud, truth=None) -> dict:
    from towerskel.core.sparse.fit import fitted_points
    from towerskel.core.sparse.targets import legs_on_points

    ev = lat.meta.get("evidence") or {}
    sup = np.asarray(lat.edge_attrs.get("support", np.zeros(0)), dtype=float)
    origin = np.asarray(lat.edge_attrs.get("origin", np.array([], dtype=object)), dtype=object)
    measured = origin == "measured"
    L = lat.edge_lengths()
    out = {"sup": float(np.median(sup)) if len(sup) else 0.0,
           "sup70": float((sup >= MEASURED_SHARE).mean()) if len(sup) else 0.0,
           "body": ev.get("body_coverage") or 0.0,
           "unsup": int((measured & (sup < MEASURED_SHARE)).sum()) if len(sup) else 0,
           "inf": int((~measured).sum()) if len(origin) else 0,
           # the share of the measured members' length without a point within the tolerance
           "far": float(((1.0 - sup) * L)[measured].sum() / max(L[measured].sum(), 1e-12)) if len(sup) else None}
    # the legs on the faces the scan saw (a point within 0.6 m of the leg in half of its 0.5 m height bins):
    # the least share of those bins where the nearest point lies within 0.2 m of the leg
    xyz = fitted_points(cloud)[0] + cloud.offset
    legs = [g for g in legs_on_points(lat, xyz - lat.offset) if g["seen"] >= 0.5]
    out["legs0.2"] = min(g["on"] for g in legs) if legs else None
    out["legs seen"] = len(legs)
    if truth is not None:  # the same for the true legs: the nearest point may be a brace's end, not the leg's
        legs = [g for g in legs_on_points(truth, xyz - truth.offset) if g["seen"] >= 0.5]
        out["truth legs0.2"] = min(g["on"] for g in legs) if legs else None
    return out


#: the cloud as the yardstick, as for a real tower: a member is invented with less than half its length
#: within this of a point, a point unexplained farther than this from every member (m)
CLOUD_TOL = 0.25
#: near-duplicate members: within this (m), parallel to DUP_ANGLE degrees, one's middle within DUP_MID of the other
DUP_NEAR, DUP_ANGLE, DUP_MID = 1.0, 6.0, 0.15
BY_CLASS = (("leg", "leg"), ("diag", "diagonal"), ("hor", "horizontal"), ("plan", "plan"), ("arm", "arm"))


def _near_share(a, b, target_a, target_b, tol: float, step: float = 0.05) -> np.ndarray:
    """Per segment a[k] -> b[k]: the share of its length within ``tol`` of the target segments."""
    from towerskel.core.sparse.support import sample_segments

    if not len(a):
        return np.zeros(0)
    q, owner = sample_segments(a, b, step)
    t, _ = sample_segments(target_a, target_b, min(step, tol / 2))
    d, _ = cKDTree(t).query(q, distance_upper_bound=tol)
    return np.bincount(owner, weights=np.isfinite(d), minlength=len(a)) / np.bincount(owner, minlength=len(a))


def _near_duplicates(A: np.ndarray, B: np.ndarray) -> int:
    """Member pairs within DUP_NEAR, parallel to DUP_ANGLE, one's middle within DUP_MID of the other."""
    if len(A) < 2:
        return 0
    M, D = 0.5 * (A + B), B - A
    L = np.linalg.norm(D, axis=1)
    U = D / np.maximum(L, 1e-12)[:, None]
    pairs = cKDTree(M).query_pairs(DUP_NEAR + 0.5 * float(L.max()), output_type="ndarray")
    if not len(pairs):
        return 0
    i, j = pairs[:, 0], pairs[:, 1]
    par = np.abs((U[i] * U[j]).sum(axis=1)) >= np.cos(np.radians(DUP_ANGLE))
    i, j = i[par], j[par]

    def mid_to(k, m):  # distance of member k's middle from member m (a segment)
        t = np.clip(((M[k] - A[m]) * D[m]).sum(axis=1) / np.maximum(L[m] ** 2, 1e-12), 0.0, 1.0)
        return np.linalg.norm(M[k] - (A[m] + t[:, None] * D[m]), axis=1)

    return int((np.minimum(mid_to(i, j), mid_to(j, i)) <= DUP_MID).sum())


def _class_figures(lat, truth, cloud: PointCloud, tol: float) -> dict:
    """Recall by truth class, invented members (against the truth and against the cloud), duplicates."""
    out = {}
    tcls = np.asarray(truth.edge_class, dtype=object)
    for short, c in BY_CLASS:
        sel = tcls == c
        if sel.any():
            sub = truth.select_edges(sel)
            sub.edge_class = ["leg"] * sub.n_edges  # every member counted (the arms too)
            out[f"rec {short}"] = score_lattice(sub, lat, tolerance=tol)["recall"]
    shift = lat.offset - truth.offset
    A, B = lat.nodes[lat.edges[:, 0]] + shift, lat.nodes[lat.edges[:, 1]] + shift
    TA, TB = truth.nodes[truth.edges[:, 0]], truth.nodes[truth.edges[:, 1]]
    inv = _near_share(A, B, TA, TB, tol) < 0.5
    out["inv"] = int(inv.sum())
    lcls = np.asarray(lat.edge_class, dtype=object)
    out["inv by cls"] = "/".join(str(int((inv & (lcls == c)).sum())) for c in ("leg", "diagonal", "horizontal", "plan")) + \
        "/" + str(int((inv & ~np.isin(lcls, ["leg", "diagonal", "horizontal", "plan"])).sum()))
    legs = tcls == "leg"
    if legs.any() and inv.any():
        M = 0.5 * (A[inv] + B[inv])
        out["inv leg"] = int((_near_share(M, M, TA[legs], TB[legs], 0.5, step=1.0) > 0).sum())
    else:
        out["inv leg"] = 0
    out["dups"] = _near_duplicates(A, B)
    # the cloud as the yardstick (global coordinates to the lattice's frame)
    P = cloud.xyz + cloud.offset - lat.offset
    A0, B0 = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
    inv_cloud = _near_share(A0, B0, P, P, CLOUD_TOL) < 0.5
    out["inv cloud"] = int(inv_cloud.sum())
    # the cloud's judge against the truth's, member by member: invented by both, by the cloud only (a true
    # member the points do not back: the judge's false alarm), by the truth only (a false member on points)
    out["judge"] = (int((inv & inv_cloud).sum()), int((inv_cloud & ~inv).sum()), int((inv & ~inv_cloud).sum()))
    if lat.n_edges:
        from towerskel.core.sparse.support import sample_segments

        q, _ = sample_segments(A0, B0, 0.05)
        d, _ = cKDTree(q).query(P, distance_upper_bound=CLOUD_TOL)
        out["unexpl"] = float(np.mean(~np.isfinite(d)))
    return out


class _Candidates:
    """The sparse path's candidate lattices of the last run (``sparse.choice.choose`` wrapped), to score each."""

    def __init__(self):
        from towerskel.core.sparse import choice

        self.last, self._choose = {}, choice.choose

        def spy(candidates, *args, **kw):
            self.last = dict(candidates)
            return self._choose(candidates, *args, **kw)

        choice.choose = spy


CANDIDATES = None
#: the by-class and cloud-yardstick figures (UAV scans; ``--by-class`` or ``--real``)
BY_CLASS_FIGURES = False
#: (support, coverage, score, precision, recall) of every candidate of every run with a truth
POOL: list = []


def run_case(label: str, cloud: PointCloud, truth=None, tol: float = 0.2, voxel: bool = False) -> list[dict]:
    rows = []
    variants = [("default", PipelineParams(resolution=None, threshold=None))]
    if voxel:
        variants.append(("-r 0.3 -t 1", PipelineParams(resolution=0.3, threshold=1)))
    for name, params in variants:
        t0 = time.perf_counter()
        job = run_job(JobSpec(cloud=cloud, params=params, clean=True))
        sec = time.perf_counter() - t0
        lat = job.clean
        row = {"case": label, "run": name, "points": len(cloud), "s": sec, **_cloud_figures(lat, cloud, truth)}
        ch = lat.meta.get("lattice_choice") or {}
        row["chose"] = ch.get("chosen", lat.meta.get("stage", ""))
        fit = (ch.get("candidates") or {}).get("structure")
        row["fit score"] = fit["score"] if fit else None
        traced = (ch.get("candidates") or {}).get("traced") or {}
        row["traced legs"] = traced.get("legs")  # why a framed lattice was made and chosen: the traced one's legs
        row["framed made"] = "framed" in (ch.get("candidates") or {})
        if truth is not None:
            sc = score_lattice(truth, lat, tolerance=tol)
            row.update({"rec": sc["recall"], "prec": sc["precision"], "joints": sc["joints_found"],
                        "pieces": sc["pieces_per_member"],
                        "seen": (truth.meta.get("pylon") or {}).get("seen_length_share")})
            if BY_CLASS_FIGURES:
                row.update(_class_figures(lat, truth, cloud, tol))
            seen = np.asarray(truth.meta.get("member_seen") or [], dtype=float) >= SEEN_SHARE
            if len(seen) == truth.n_edges and seen.any():  # the recall of what the scan shows
                row["rec seen"] = score_lattice(truth.select_edges(seen), lat, tolerance=tol)["recall"]
            if CANDIDATES is not None and name == "default":
                for cname, clat in CANDIDATES.last.items():
                    c = score_lattice(truth, clat, tolerance=tol)
                    row[f"{cname} rec/prec"] = f"{c['recall']:.2f}/{c['precision']:.2f}"
                    f = (ch.get("candidates") or {}).get(cname, {})
                    POOL.append((f.get("support"), f.get("coverage"), f.get("score"), c["precision"], c["recall"]))
        rows.append(row)
        print(_line(row), flush=True)
    return rows


COLUMNS = ("case", "run", "points", "chose", "traced legs", "rec", "rec seen", "prec", "joints", "seen", "sup", "sup70", "body", "unsup",
           "inf", "far", "legs seen", "legs0.2", "truth legs0.2", "s")
CLASS_COLUMNS = ("rec leg", "rec diag", "rec hor", "rec plan", "rec arm", "pieces", "inv", "inv by cls", "inv leg", "dups",
                 "inv cloud", "unexpl", "judge")


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, tuple):
        return "/".join(map(str, v))
    if isinstance(v, float):
        return f"{v:.2f}" if abs(v) < 100 else f"{v:.0f}"
    return str(v)


def _line(row: dict) -> str:
    extra = [f"{k} {v}" for k, v in row.items() if k.endswith("rec/prec")]
    cols = COLUMNS + (CLASS_COLUMNS if BY_CLASS_FIGURES else ())
    return " | ".join(_fmt(row.get(c)) for c in cols) + (" | " + ", ".join(extra) if extra else "")


def _rank_corr(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3:
        return float("nan")
    ra = np.argsort(np.argsort(a[ok])).astype(float)
    rb = np.argsort(np.argsort(b[ok])).astype(float)
    return float(np.corrcoef(ra, rb)[0, 1])


def summary(rows: list[dict], kind: str, seeds=None, label: str = "") -> None:
    sel = [r for r in rows if r["case"].startswith(kind) and r["run"] == "default"
           and (seeds is None or r.get("seed") in seeds)]
    if not sel:
        return
    print(f"\n{kind.strip()}{label}: {len(sel)} runs, median / worst")
    for key, worst in (("rec", min), ("rec seen", min), ("prec", min), ("joints", min), ("sup", min), ("sup70", min), ("body", min),
                       ("unsup", max), ("inf", max), ("far", max), ("legs0.2", min), ("truth legs0.2", min),
                       ("rec leg", min), ("rec diag", min), ("rec hor", min), ("rec plan", min), ("rec arm", min),
                       ("pieces", max), ("inv", max), ("inv leg", max), ("dups", max), ("inv cloud", max),
                       ("unexpl", max), ("s", max)):
        vals = [r[key] for r in sel if r.get(key) is not None]
        if vals:
            print(f"  {key:13s} {np.median(vals):8.3f} {worst(vals):8.3f}")
    truth = [r for r in sel if r.get("rec") is not None]
    if len(truth) >= 3:
        print("  rank correlation, cloud-only figure vs truth:  sup70~prec %.2f  body~rec %.2f  sup~prec %.2f" % (
            _rank_corr([r["sup70"] for r in truth], [r["prec"] for r in truth]),
            _rank_corr([r["body"] for r in truth], [r["rec"] for r in truth]),
            _rank_corr([r["sup"] for r in truth], [r["prec"] for r in truth])))


#: the by-path table's figures (median per group) and its judge's columns
PATH_FIGURES = ("traced legs", "rec", "prec", "rec leg", "rec diag", "rec hor", "rec plan", "rec arm", "inv", "dups",
                "inv cloud", "unexpl")


def by_path(rows: list[dict], held_out=()) -> None:
    """Per scan kind and chosen path (traced / framed / structure / voxel), tuned seeds and ``held_out`` apart:
    the runs, the median of the truth and cloud-yardstick figures, and the cloud's judge against the truth's
    over all the group's lattice members -- ``both`` invented by both, ``cloud only`` (a true member the points
    do not back), ``truth only`` (a false member lying on points); ``judge prec`` = both / (both + cloud only):
    how often "invented by the cloud" is false by the truth; ``judge rec`` = both / (both + truth only): the
    share of the false members the cloud finds."""
    sel = [r for r in rows if r["run"] == "default" and r.get("rec") is not None]
    if not sel:
        return
    kinds = sorted({r["case"].split()[0] for r in sel})
    print("\nby chosen path (median per group; judge: the cloud's 'invented' against the truth's, members summed)")
    head = ("kind", "path", "seeds", "runs") + PATH_FIGURES + ("both", "cloud only", "truth only", "judge prec", "judge rec")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for kind in kinds:
        for path in ("traced", "framed", "structure", "voxel"):
            for label, keep in (("tuned", lambda s: s not in held_out), ("held out", lambda s: s in held_out)):
                g = [r for r in sel if r["case"].split()[0] == kind and r.get("chose") == path and keep(r.get("seed"))]
                if not g:
                    continue
                med = []
                for k in PATH_FIGURES:
                    v = [r[k] for r in g if r.get(k) is not None]
                    med.append(_fmt(float(np.median(v))) if v else "-")
                j = np.array([r["judge"] for r in g if r.get("judge")], dtype=float).reshape(-1, 3).sum(axis=0)
                jp = j[0] / (j[0] + j[1]) if j[0] + j[1] else float("nan")
                jr = j[0] / (j[0] + j[2]) if j[0] + j[2] else float("nan")
                seeds = " ".join(str(s) for s in sorted({r.get("seed") for r in g}))
                print("| " + " | ".join([kind, path, f"{label} {seeds}", str(len(g))] + med +
                                        [f"{int(j[0])}", f"{int(j[1])}", f"{int(j[2])}", f"{jp:.2f}", f"{jr:.2f}"]) + " |")


def main(argv=None) -> int:
    from towerskel.core.synthetic.pylon_families import FAMILIES, HEAVY_SUFFIX, REAL_SUFFIX
    from towerskel.core.synthetic.pylons import PYLON_TYPES, pylon_spec, sample_pylon
    from towerskel.core.synthetic.uav import sample_uav_pylon, uav_pylon_spec

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--families", nargs="+", default=list(FAMILIES))
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--scans", nargs="+", default=["uav", "airborne", "ahn"], choices=["uav", "airborne", "ahn"])
    ap.add_argument("--densities", nargs="+", type=float, default=[10.0, 20.0, 40.0],
                    help="airborne pulses per square metre")
    ap.add_argument("--tol", type=float, default=0.2, help="scoring tolerance for UAV scans (m); airborne: 1.5x")
    ap.add_argument("--voxel", action="store_true", help="also run -r 0.3 -t 1 --clean on each cloud")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--held-out", nargs="+", type=int, default=[],
                    help="seeds summarised apart (held out: no constant tuned on them)")
    ap.add_argument("--unclassified", action="store_true",
                    help="also run each UAV scan whole, without its classes (ground, trees, wires)")
    ap.add_argument("--real", action="store_true",
                    help="the families' <family>+real variants (as scanned 500 kV towers look, dense flight) beside "
                         "them, with the by-class figures")
    ap.add_argument("--heavy", action="store_true",
                    help="the families' <family>+heavy variants (the +real ones with a heavy body: 1.5-2x as wide, "
                         "legs built up of four angles), with the by-class figures")
    ap.add_argument("--angles", action="store_true",
                    help="with --real: the variants also with angle sections (members as L angles: two flanges)")
    ap.add_argument("--by-class", action="store_true",
                    help="recall by class, pieces, invented members and duplicates (and the cloud-yardstick figures)")
    ap.add_argument("--by-path", action="store_true",
                    help="with the by-class figures: a table per chosen path (traced / framed / ...), held-out seeds "
                         "apart, with the cloud's judge of invented members against the truth's")
    ap.add_argument("--candidates", action="store_true",
                    help="also score every candidate of the sparse path (the structure fit: the default before)")
    ap.add_argument("--rows-json", metavar="FILE", help="also write every run's figures to FILE (JSON lines)")
    a = ap.parse_args(argv)
    global CANDIDATES, BY_CLASS_FIGURES
    BY_CLASS_FIGURES = a.by_class or a.real or a.heavy or a.by_path
    if a.candidates:
        CANDIDATES = _Candidates()
    if a.quick:
        a.families, a.seeds, a.densities = ["donau", "cathead", "wineglass", "portal"], [0], [20.0]
    print(" | ".join(COLUMNS + (CLASS_COLUMNS if BY_CLASS_FIGURES else ())))
    rows = []
    if "uav" in a.scans:
        variants = [] if a.heavy and not a.real else [(f, "uav", {}) for f in a.families]
        if a.real:
            variants += [(f + REAL_SUFFIX, "uav+real", {}) for f in a.families if f != "portal"]
            if a.angles:
                variants += [(f + REAL_SUFFIX, "uav+real+angles", {"angle_sections": True}) for f in a.families
                             if f != "portal"]
        if a.heavy:
            variants += [(f + HEAVY_SUFFIX, "uav+heavy", {}) for f in a.families if f != "portal"]
        for fam, prefix, changes in variants:
            for seed in a.seeds:
                cloud, truth, _ = sample_uav_pylon(uav_pylon_spec(fam, seed, **changes), seed)
                name = fam.replace(REAL_SUFFIX, "").replace(HEAVY_SUFFIX, "")
                rows += run_case(f"{prefix} {name} s{seed}", _pylon_class(cloud), truth, a.tol,
                                 a.voxel)
                if a.unclassified:  # the whole scan, no classes: ground, trees, every wire
                    rows += run_case(f"uav-all {fam} s{seed}", PointCloud(cloud.xyz, offset=cloud.offset),
                                     truth, a.tol, a.voxel)
    if "airborne" in a.scans:
        for kind in PYLON_TYPES:
            for seed in a.seeds:
                for d in a.densities:
                    cloud, truth, _ = sample_pylon(pylon_spec(kind, seed or None, density=d), seed)
                    rows += run_case(f"airborne {kind} s{seed} {d:g}/m2", _pylon_class(cloud), truth, 1.5 * a.tol,
                                     a.voxel)
    if "ahn" in a.scans:
        if AHN.exists():
            from towerskel.core.io import read_cloud

            rows += run_case("ahn pylon_07CZ2_14", read_cloud(AHN), None, a.tol, a.voxel)
        else:
            print(f"(the AHN pylon is not at {AHN}: skipped)")
    for r in rows:
        r["seed"] = next((int(w[1:]) for w in r["case"].split() if w[:1] == "s" and w[1:].isdigit()), None)
    if a.rows_json:
        import json

        with open(a.rows_json, "w") as fh:
            for r in rows:
                fh.write(json.dumps(r, default=lambda v: v.item() if hasattr(v, "item") else str(v)) + "\n")
    tuned = [s for s in a.seeds if s not in a.held_out]
    for kind in ("uav ", "uav+real ", "uav+real+angles", "uav+heavy", "uav-all", "airborne", "ahn"):
        if a.held_out and kind != "ahn":
            summary(rows, kind, tuned, f", seeds {' '.join(map(str, tuned))}")
            summary(rows, kind, a.held_out, f", held-out seeds {' '.join(map(str, a.held_out))}")
        else:
            summary(rows, kind)
    if a.by_path:
        by_path(rows, set(a.held_out))
    if POOL:
        P = np.array([[np.nan if v is None else v for v in r] for r in POOL], dtype=float)
        f1 = 2 * P[:, 3] * P[:, 4] / np.maximum(P[:, 3] + P[:, 4], 1e-12)
        print(f"\nevery candidate of every run ({len(P)}): rank correlation of the cloud-only figures with the truth: "
              f"support~precision {_rank_corr(P[:, 0], P[:, 3]):.2f}, coverage~recall {_rank_corr(P[:, 1], P[:, 4]):.2f}, "
              f"score~F1 {_rank_corr(P[:, 2], f1):.2f}")
    if CANDIDATES is not None:
        for kind in ("uav ", "uav-all", "airborne"):
            sel = [r for r in rows if r["case"].startswith(kind) and r["run"] == "default"]
            for cname in ("structure", "traced", "framed", "voxel"):
                vals = [tuple(map(float, r[f"{cname} rec/prec"].split("/"))) for r in sel if f"{cname} rec/prec" in r]
                if vals:
                    v = np.array(vals)
                    print(f"{kind.strip()} candidate {cname:9s} ({len(v)} runs): rec median {np.median(v[:, 0]):.3f} worst "
                          f"{v[:, 0].min():.3f}, prec median {np.median(v[:, 1]):.3f} worst {v[:, 1].min():.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
