#!/usr/bin/env python3
"""The UAV-LiDAR pylon generator measured: every family x seeds, what the scans hold and how fast they are made.

    .venv/bin/python scripts/benchmark_uav.py                      # 9 families x seeds 0-2 (drawn pylons and flights)
    .venv/bin/python scripts/benchmark_uav.py --nominal            # the nominal pylons and the default flight, seed 0
    .venv/bin/python scripts/benchmark_uav.py --write /tmp/uav     # also write each scan (LAZ, truth, JSON) there

Per case (``towerskel.core.synthetic.uav``: ``uav_pylon_spec(family, seed)``, ``sample_uav_pylon(spec, seed)``,
what ``towerskel generate --pylon FAMILY --scan uav --random-tower --seed S`` writes): the passes, the points
on the pylon's members and in class 15 (members, insulator strings, mislabelled wire points), the median
distance from each member point to its nearest neighbour (the spacing along members), the points per metre
of member on the face towards the nearest flight line against the face away from it, and the evidence of
the truth lattice itself in the class-15 points (``towerskel.core.evidence`` with the tolerance from that
spacing and the scan's noise): the median and least member support, the share of members supported (70 %
of their length) and the body coverage, and the share of the truth's length that its own points show
(``seen length``, :func:`towerskel.core.synthetic.uav.member_visibility`) -- the ceiling a lattice drawn
from the cloud can reach.  ``s`` is the median over ``--repeat`` runs of building the truth
and scanning; ``x air`` the same against the airborne scan of the same pylon (20 pulses/m2) in the same run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from towerskel.core.evidence import cloud_coverage, evidence_tolerance, member_evidence
from towerskel.core.synthetic.airborne import scan as airborne_scan
from towerskel.core.synthetic.pylon_families import FAMILIES
from towerskel.core.synthetic.pylons import CLASS_PYLON, build_pylon
from towerskel.core.synthetic.uav import sample_uav_pylon, uav_pylon_spec, write_uav_pylon


def _median_seconds(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def case(kind: str, seed: int | None, repeat: int, write: Path | None) -> dict:
    spec = uav_pylon_spec(kind, seed)
    s = seed or 0
    cloud, truth, wires, labels = sample_uav_pylon(spec, s, with_labels=True)
    sec = _median_seconds(lambda: sample_uav_pylon(spec, s), repeat)
    air = _median_seconds(lambda: airborne_scan(*build_pylon(spec.pylon), spec.pylon, s, "air"), repeat)
    member = labels >= 0
    p = cloud.xyz[member] + cloud.offset - truth.offset
    d, _ = cKDTree(p).query(p, k=2)
    spacing = float(np.median(d[:, 1]))
    face = np.asarray(truth.meta["member_face"])
    length = truth.edge_lengths()
    near_face = 0 if spec.scan.passes[int(np.argmin([abs(o) for o, _ in spec.scan.passes]))][0] >= 0 else 2
    dens = [np.isin(labels[member], np.flatnonzero(face == f)).sum() / max(length[face == f].sum(), 1e-9)
            for f in (near_face, 2 - near_face)]
    c15 = cloud.classification == CLASS_PYLON
    q = cloud.xyz[c15] + cloud.offset - truth.offset
    tol = evidence_tolerance(spacing, spec.scan.noise)
    ev = member_evidence(truth, q, tol)
    cov = cloud_coverage(truth, q, tol)
    row = {"case": f"{kind} s{seed}" if seed is not None else f"{kind} nominal",
           "passes": " ".join(f"{o:+.0f}/{h:.0f}" for o, h in spec.scan.passes),
           "bracing": "/".join(spec.pylon.bracing) if hasattr(spec.pylon, "bracing") else "X/X",
           "member pts": int(member.sum()), "class 15": int(c15.sum()), "all pts": len(cloud),
           "spacing m": round(spacing, 3), "near/far pts/m": f"{dens[0]:.2f}/{dens[1]:.2f}",
           "tol m": round(tol, 3), "support med": round(float(np.median(ev.support)), 3),
           "support min": round(float(ev.support.min()), 3),
           "supported": round(float(np.mean(ev.support >= 0.7)), 3),
           "body cov": cov["body_coverage"], "seen length": truth.meta["pylon"]["seen_length_share"],
           "s": round(sec, 3), "x air": round(sec / air, 2)}
    if write is not None:
        write_uav_pylon(write / row["case"].replace(" ", "_"), spec, s)
    return row


def table(rows: list[dict]) -> str:
    keys = list(dict.fromkeys(k for r in rows for k in r))

    def cell(v):
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(cell(r.get(k, "")) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--families", nargs="+", default=list(FAMILIES), choices=FAMILIES)
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--nominal", action="store_true", help="the nominal pylons and the default flight only")
    ap.add_argument("--repeat", type=int, default=3, help="runs timed per case (median; default 3)")
    ap.add_argument("--write", metavar="DIR", type=Path, help="write each scan into DIR/<case>/")
    args = ap.parse_args(argv)
    seeds = [None] if args.nominal else args.seeds
    rows = [case(k, s, args.repeat, args.write) for k in args.families for s in seeds]
    print(table(rows))
    for key in ("member pts", "spacing m", "support med", "supported", "body cov", "seen length", "s", "x air"):
        v = np.array([r[key] for r in rows], dtype=float)
        print(f"{key}: median {np.median(v):.3f}, range {v.min():.3f}-{v.max():.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
