"""Benchmark the appliance inventory on generated towers against their truth.

For each case (tower shape x appliance layout x layout seed x noise kind x
points): build the tower with its appliances, sample its cloud, run the one
job (automatic parameters, clean lattice), take the inventory
(:func:`towerskel.core.inventory.take_inventory`) and score it against the
generator's truth (:func:`towerskel.core.inventory.score_inventory`): per type
recall and precision, RAD centre error (3-D), azimuth and tilt errors, size
errors (relative: length and width of panels and radio units, a dish's
diameter, an omni's length) -- against the targets: recall and precision
>= 0.95 per type, RAD centre within 5 cm, azimuth within 2 deg, tilt within
1 deg, size within 10 %.  Prints one line per case, then the table per type
over all cases (errors: the 95th percentile and the largest).

Seeds: the detector was developed on layout seeds 0-2 (busy), 0-4
(random), 10-13 (all three layouts) and 1-3 (light at 700 k points); the
table of docs/benchmarks.md is seeds 14 and 15 (the default; held out until
b3421bb, looked at for 3b241ed, which was checked on 21 and 22);
``--seeds`` chooses others to hold out.  ``--items`` prints, per case, the
items missed, found falsely or measured outside the targets, with the
nearest items of the other side.

    .venv/bin/python scripts/benchmark_appliances.py                        # every case, 6.2 M and 2 M points
    # the table of docs/benchmarks.md:
    .venv/bin/python scripts/benchmark_appliances.py --points 2000000 --cases default:busy default:random default:light --noise default noisy
    .venv/bin/python scripts/benchmark_appliances.py --quick                # one small case per layout
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace

import numpy as np

from towerskel.core.inventory import score_inventory, take_inventory
from towerskel.core.job import JobSpec, run_job
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.appliances import appliance_records
from towerskel.core.synthetic.tower import CLOUD_FIELDS

TYPES = ("panel", "rru", "dish", "omni")
TARGETS = {"recall": 0.95, "precision": 0.95, "centre_m": 0.05, "azimuth_deg": 2.0, "tilt_deg": 1.0, "size_rel": 0.10}


def case_spec(shape: str, layout: str, seed: int, noise: str):
    spec = get_preset(shape, appliances=layout, appliance_seed=seed)
    look = get_preset(noise)
    return replace(spec, **{f: getattr(look, f) for f in CLOUD_FIELDS})


def run_case(shape: str, layout: str, seed: int, noise: str, points: int, cloud_seed: int) -> dict:
    spec = case_spec(shape, layout, seed, noise)
    truth = build_tower(spec)
    cloud = sample_cloud(truth, points, seed=cloud_seed)
    t0 = time.perf_counter()
    job = run_job(JobSpec(cloud=cloud, clean=True))
    t_job = time.perf_counter() - t0
    w, c = time.perf_counter(), time.process_time()
    inv = take_inventory(job.clean, cloud.xyz_at(job.clean.offset), crs=cloud.crs)
    t_inv, c_inv = time.perf_counter() - w, time.process_time() - c
    want = appliance_records(truth)
    score = score_inventory(want, inv["records"])
    return {"shape": shape, "layout": layout, "seed": seed, "noise": noise, "points": points, "job_s": t_job,
            "inventory_s": t_inv, "inventory_cpu_s": c_inv, "score": score, "truth": len(want),
            "found": len(inv["records"]), "items": item_lines(want, inv["records"])}


def item_lines(want: list, found: list) -> list[str]:
    """One line per true item missed (with the two found items nearest it), per found item matching nothing
    (with the two true items nearest it) and per matched item measured outside the targets."""
    from towerskel.core.inventory.score import SIZE_DIMS, match

    pairs = match(want, found)
    mt, mf = {i for i, _ in pairs}, {j for _, j in pairs}

    def near(item, others, used):
        d = sorted((float(np.linalg.norm(np.subtract(o.centre, item.centre))), k) for k, o in enumerate(others))
        return ", ".join(f"{others[k].type}{'*' if k in used else ''} {dist:.2f} m {np.round(others[k].size, 2)}"
                         for dist, k in d[:2])

    out = []
    for i, j in pairs:
        t, f = want[i], found[j]
        dims = list(SIZE_DIMS[t.type])
        errs = {"centre": float(np.linalg.norm(np.subtract(f.centre, t.centre))) > TARGETS["centre_m"],
                "size": float(np.max(np.abs(np.array(f.size)[dims] / np.array(t.size)[dims] - 1))) > TARGETS["size_rel"]}
        if t.boresight is not None and f.boresight is not None:
            errs["azimuth"] = abs((f.azimuth_deg - t.azimuth_deg + 180) % 360 - 180) > TARGETS["azimuth_deg"]
            errs["tilt"] = abs(f.tilt_deg - t.tilt_deg) > TARGETS["tilt_deg"]
        bad = [k for k, v in errs.items() if v]
        if bad:
            out.append(f"off ({', '.join(bad)}) {t.type} {t.id} [{t.mount_ref}] size {np.round(t.size, 2)} -> "
                       f"{np.round(f.size, 2)}, centre {np.linalg.norm(np.subtract(f.centre, t.centre)):.3f} m")
    for i, t in enumerate(want):
        if i not in mt:
            out.append(f"missed {t.type} {t.id} {np.round(t.size, 2)} z {t.centre[2]:.1f} [{t.mount_ref}]; nearest "
                       f"found: {near(t, found, mf)}")
    for j, f in enumerate(found):
        if j not in mf:
            out.append(f"false {f.type} {np.round(f.size, 2)} z {f.centre[2]:.1f}, {f.points} points; nearest "
                       f"true: {near(f, want, mt)}")
    return out


def _line(r: dict) -> str:
    parts = [f"{r['shape']}/{r['layout']} seed {r['seed']} {r['noise']} {r['points'] / 1e6:.1f}M:"]
    for t in TYPES:
        s = r["score"].get(t)
        if s:
            parts.append(f"{t} {s['matched']}/{s['true']} (+{s['found'] - s['matched']})")
    parts.append(f"inventory {r['inventory_s']:.1f} s ({r['inventory_cpu_s']:.1f} CPU)")
    return " ".join(parts)


def table(rows: list) -> list[dict]:
    out = []
    for t in TYPES:
        true = sum(r["score"].get(t, {}).get("true", 0) for r in rows)
        found = sum(r["score"].get(t, {}).get("found", 0) for r in rows)
        matched = sum(r["score"].get(t, {}).get("matched", 0) for r in rows)
        row = {"type": t, "true": true, "found": found, "matched": matched,
               "recall": matched / true if true else None, "precision": matched / found if found else None}
        for k in ("centre_m", "azimuth_deg", "tilt_deg", "size_rel", "depth_rel"):
            vals = [r["score"][t][f"{k}_max"] for r in rows if r["score"].get(t, {}).get(f"{k}_max") is not None]
            p95 = [r["score"][t][f"{k}_p95"] for r in rows if r["score"].get(t, {}).get(f"{k}_p95") is not None]
            row[f"{k} p95"] = max(p95) if p95 else None
            row[f"{k} max"] = max(vals) if vals else None
        out.append(row)
    return out


def _fmt(v, k):
    if v is None:
        return "-"
    if k in ("recall", "precision"):
        return f"{v:.3f}"
    if k.startswith("centre"):
        return f"{100 * v:.1f} cm"
    if k.startswith(("size", "depth")):
        return f"{100 * v:.1f} %"
    if isinstance(v, float):
        return f"{v:.2f}"
    return str(v)


def print_table(tab: list[dict]) -> None:
    cols = list(tab[0])
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for row in tab:
        print("| " + " | ".join(_fmt(row[c], c) for c in cols) + " |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, nargs="+", default=[6_200_000, 2_000_000])
    ap.add_argument("--cases", nargs="+", default=["default:busy", "default:random", "triangular:random",
                                                   "tall-slender:busy"],
                    help="shape:layout pairs (a tower preset and an appliance layout)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[14, 15],
                    help="layout seeds (held out: not 0-4 nor 10-13)")
    ap.add_argument("--noise", nargs="+", default=["default", "noisy", "site"],
                    help="presets whose cloud options (noise kinds) the clouds take")
    ap.add_argument("--cloud-seed", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="one 2 M-point case per layout, default noise")
    ap.add_argument("--json", metavar="FILE", help="also write every case's scores as JSON")
    ap.add_argument("--items", action="store_true",
                    help="per case, a line per item missed, found falsely or measured outside the targets")
    args = ap.parse_args(argv)
    if args.quick:
        args.points, args.seeds, args.noise = [2_000_000], args.seeds[:1], ["default"]
    rows = []
    for n in args.points:
        for case in args.cases:
            shape, layout = case.split(":")
            for seed in args.seeds:
                for noise in args.noise:
                    r = run_case(shape, layout, seed, noise, n, args.cloud_seed)
                    rows.append(r)
                    print(_line(r), flush=True)
                    if args.items:
                        for line in r["items"]:
                            print("    " + line, flush=True)
    for n in args.points:
        sub = [r for r in rows if r["points"] == n]
        print(f"\n{n / 1e6:.1f} M points, {len(sub)} towers, "
              f"{sum(r['truth'] for r in sub)} appliances; inventory median "
              f"{np.median([r['inventory_s'] for r in sub]):.1f} s wall, "
              f"{np.median([r['inventory_cpu_s'] for r in sub]):.1f} s CPU")
        print_table(table(sub))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1, default=lambda o: None if isinstance(o, float) and math.isnan(o) else o)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
