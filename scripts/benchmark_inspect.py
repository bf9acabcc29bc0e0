"""Benchmark the inspection on generated towers of known tilt, twist, bow and antenna downtilt.

For each case (points, tilt, twist): build the tower (the ``inspection``
preset's bow and downtilts, with the tilt and twist given), sample its cloud
(default noise), run the one job (automatic parameters, clean lattice), then
time the inspection and the HTML report on their own, and compare with the
truth the generator recorded:

* top plumb offset error (m) against 1 cm + 10 % of the true offset;
* largest twist error over the levels (degrees) against 0.2;
* bow error of the bowed panel (m) against 1 cm, and the largest bow read on a straight panel;
* antenna azimuth and downtilt errors (degrees) against 2 and 1.

Seconds are wall clock and process CPU (steadier on a shared machine).

``--unseen``: towers the inspection was not tuned on -- the ``tilted``
preset and random towers of the generator's family (``random_spec``: 20-60
m, square, rectangular or triangular, X, K, single-diagonal or mixed bracing,
angle, round or box members), each with a tilt, tilt azimuth and twist
drawn from its seed -- one row per tower, the measured figures against the
truth at the same height (the truth's levels interpolated):

* base: the height of the lowest level measured (the ground is 0);
* top: the highest level the summary states, against the tower's height;
* plumb error of that top level's offset from the base's vertical (cm)
  against 1 cm + 10 % of the true offset, with the stated σ;
* twist error at the top (degrees) against 0.2, with σ, and the largest
  error over all measured levels with the share of levels within 2 σ;
* levels measured / not measured, warnings.

    .venv/bin/python scripts/benchmark_inspect.py                           # 6.2 M and 2 M points, 3 cases each
    .venv/bin/python scripts/benchmark_inspect.py --points 2000000 --cases 0.1,0.5 1.0,3.0
    .venv/bin/python scripts/benchmark_inspect.py --unseen --points 2000000   # tilted preset + random towers
    .venv/bin/python scripts/benchmark_inspect.py --unseen --tilted-seeds 1 2 --random-seeds 0 3 5
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from towerskel.core.inspection import inspect_tower, write_inspection_html
from towerskel.core.job import JobSpec, run_job
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud


def _timed(fn, *a, **kw):
    w, c = time.perf_counter(), time.process_time()
    out = fn(*a, **kw)
    return out, time.perf_counter() - w, time.process_time() - c


def run_case(points: int, tilt: float, twist: float, seed: int) -> dict:
    spec = replace(get_preset("inspection"), tilt_deg=tilt, twist_deg=twist)
    truth = build_tower(spec)
    want = truth.meta["inspection_truth"]
    cloud = sample_cloud(truth, points, seed=seed)
    job = run_job(JobSpec(cloud=cloud, clean=True))
    r, w_i, c_i = _timed(inspect_tower, job.clean, cloud)
    with tempfile.TemporaryDirectory() as d:
        _, w_h, c_h = _timed(write_inspection_html, r, job.clean, Path(d) / "r.html",
                             cloud_xyz=cloud.xyz_at(job.clean.offset))
    row = {"points": points, "tilt": tilt, "twist": twist, "inspect s": w_i, "report s": w_h,
           "cpu s": c_i + c_h}
    lv = r["plumb"].get("levels", [])
    if lv:
        top = lv[-1]
        wt = min(want["levels"], key=lambda x: abs(x["height_m"] - top["height_m"]))
        row["top h"] = top["height_m"]
        row["plumb err m"] = math.hypot(top["offset_x_m"] - wt["offset_x_m"], top["offset_y_m"] - wt["offset_y_m"])
        row["plumb tol m"] = 0.01 + 0.1 * wt["offset_m"]
        row["twist err"] = max(abs(a["twist_deg"] - min(want["levels"], key=lambda x: abs(x["height_m"] - a["height_m"]))
                                   ["twist_deg"]) for a in lv)
    panels = [p for p in r["straightness"].get("panels", []) if p["measured"]]
    if panels and "bow" in want:
        frm = np.array(want["bow"]["from"])
        cand = [p for p in panels if abs(p["z_from_m"] - frm[2]) < 0.3]  # the bowed panel's level
        bowed = max(cand, key=lambda p: p["bow_m"]) if cand else None
        row["bow err m"] = abs(bowed["bow_m"] - want["bow"]["bow_m"]) if bowed else float("nan")
        row["false bow m"] = max((p["bow_m"] for p in panels if p is not bowed), default=0.0)
    az, dt = [], []
    items = [a for a in r["antennas"]["items"] if a["kind"] == "panel"]
    for w in want["antennas"]:
        if not items:
            break
        got = min(items, key=lambda a: math.hypot(a["x"] - w["x"], a["y"] - w["y"]))
        az.append(abs((got["azimuth_deg"] - w["azimuth_deg"] + 180) % 360 - 180))
        dt.append(abs(got["downtilt_deg"] - w["downtilt_deg"]))
    row["panels"] = f"{len(items)}/{len(want['antennas'])}"
    row["az err"] = max(az) if az else float("nan")
    row["tilt err"] = max(dt) if dt else float("nan")
    return row


def unseen_spec(kind: str, seed: int):
    """A tower of ``kind`` ("tilted" or "random") with its tilt, azimuth and twist drawn from ``seed``."""
    from towerskel.core.synthetic.family import random_spec

    rng = np.random.default_rng([seed, 0x696E73])  # the deformation's own stream
    tilt, az, twist = round(float(rng.uniform(0.2, 1.0)), 2), round(float(rng.uniform(0, 360)), 1), \
        round(float(rng.uniform(-2.5, 2.5)), 2)
    base = random_spec(seed, base=get_preset("default")) if kind == "random" else get_preset("tilted")
    return replace(base, tilt_deg=tilt, tilt_azimuth_deg=az, twist_deg=twist), (tilt, az, twist)


def compare_unseen(r: dict, want: dict) -> dict:
    """The measured plumb and twist against the truth at the same heights (see the module doc)."""
    p = r["plumb"]
    row = {"levels": 0, "not measured": len(p.get("not_measured") or []), "warnings": len(p.get("warnings") or [])}
    if not p.get("measured"):
        row["note"] = p.get("reason", "")[:60]
        return row
    wl = want["levels"]
    hz = np.array([w["height_m"] for w in wl])

    def truth(z, key):
        return float(np.interp(z, hz, [w[key] for w in wl]))

    lv = p["levels"]
    top = next(x for x in lv if x["level"] == p["top"]["level"])
    z0 = r["frame"]["offset"][2]
    zt = top["z_m"] - z0
    row.update(levels=len(lv), **{"base m": lv[0]["z_m"] - z0, "top m": zt, "height m": float(hz[-1])})
    err = math.hypot(top["offset_x_m"] - truth(zt, "offset_x_m"), top["offset_y_m"] - truth(zt, "offset_y_m"))
    tol = 0.01 + 0.1 * truth(zt, "offset_m")
    tw = [abs(x["twist_deg"] - truth(x["z_m"] - z0, "twist_deg")) for x in lv]
    within = [e <= 2 * (x["twist_sigma_deg"] or 0) + 1e-9 for e, x in zip(tw[1:], lv[1:])]
    row.update({"plumb cm": 100 * top["offset_m"], "true cm": 100 * truth(zt, "offset_m"), "err cm": 100 * err,
                "tol cm": 100 * tol, "σ cm": 100 * top["offset_sigma_m"],
                "twist err °": abs(top["twist_deg"] - truth(zt, "twist_deg")), "σ °": top["twist_sigma_deg"],
                "max twist err °": max(tw), "within 2σ": float(np.mean(within)) if within else 1.0})
    row["ok"] = "yes" if (err <= tol and row["twist err °"] <= 0.2 and abs(row["base m"]) < 0.3) else "NO"
    return row


def run_unseen(kind: str, seed: int, points: int) -> dict:
    spec, (tilt, az, twist) = unseen_spec(kind, seed)
    truth = build_tower(spec)
    cloud = sample_cloud(truth, points, seed=seed)
    job = run_job(JobSpec(cloud=cloud, clean=True))
    r, w_i, c_i = _timed(inspect_tower, job.clean, cloud)
    row = {"tower": f"{kind} {seed}", "section": f"{spec.section[:3]} {'/'.join(sorted(set(spec.bracing))) if not isinstance(spec.bracing, str) else spec.bracing} {spec.profile}",
           "tilt °": tilt, "az °": az, "twist °": twist}
    row.update(compare_unseen(r, truth.meta["inspection_truth"]))
    row["inspect s"] = w_i
    return row


def _md(rows: list[dict]) -> str:
    cols = list(dict.fromkeys(k for r in rows for k in r))

    def cell(v):
        if isinstance(v, float):
            return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"
        return "" if v is None else str(v)

    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    out += ["| " + " | ".join(cell(r.get(c)) for c in cols) + " |" for r in rows]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, nargs="+", default=[6_200_000, 2_000_000])
    ap.add_argument("--cases", nargs="+", default=["0.1,0.5", "0.5,1.5", "1.0,3.0"], help="tilt,twist pairs (degrees)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--unseen", action="store_true", help="the tilted preset and random towers, deformed by seed")
    ap.add_argument("--tilted-seeds", type=int, nargs="*", default=[1, 2, 3, 4, 5, 6])
    ap.add_argument("--random-seeds", type=int, nargs="*", default=list(range(12)))
    args = ap.parse_args(argv)
    rows = []
    if args.unseen:
        n = args.points[-1]
        for kind, seeds in (("tilted", args.tilted_seeds), ("random", args.random_seeds)):
            for seed in seeds:
                rows.append(run_unseen(kind, seed, n))
                print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in rows[-1].items()),
                      flush=True)
        print()
        print(f"{len(rows)} towers at {n:,} points: {sum(r.get('ok') == 'yes' for r in rows)} within the targets "
              "(plumb 1 cm + 10 %, twist 0.2 deg at the top, base at the ground)")
        print(_md(rows))
        return 0
    for n in args.points:
        for case in args.cases:
            tilt, twist = (float(v) for v in case.split(","))
            rows.append(run_case(n, tilt, twist, args.seed))
            print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in rows[-1].items()),
                  flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
