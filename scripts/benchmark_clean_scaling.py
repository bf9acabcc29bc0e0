"""Time and peak memory of the cleaning against the size of the raw skeleton graph.

For every size: a noisy raw graph of that many beams (the default tower's
members plus random noise strands, ``towerskel.core.synthetic.noisy_raw``)
and a cloud sampled along it are built in a fresh process, then
``clean_lattice`` runs on them with the default parameters.  Prints one row
per size: raw nodes and beams, path vertices, cloud points, members kept,
joints, wall-clock and CPU seconds (steadier on a shared machine) and the
process's peak resident memory (``resource.getrusage``) before the cleaning
(the graph and cloud themselves) and at its end.

    .venv/bin/python scripts/benchmark_clean_scaling.py                       # 1k .. 50k beams
    .venv/bin/python scripts/benchmark_clean_scaling.py --beams 15000 --limit-gb 1
    .venv/bin/python scripts/benchmark_clean_scaling.py --points-per-m 0       # no cloud: lines on the paths

``--limit-gb`` caps each child's address space (``RLIMIT_AS``): a run that
needs more fails with MemoryError and is reported as such.  The other
benchmark, ``scripts/benchmark_clean.py``, measures the quality of the clean
lattice on whole generated towers; this one only its cost as the raw graph grows.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
args = json.loads(sys.argv[1])
from towerskel.core.synthetic.noisy_raw import noisy_raw_graph
from towerskel.core.clean import CleanParams, clean_lattice
raw, cloud = noisy_raw_graph(args["beams"], seed=args["seed"], points_per_m=args["points_per_m"])
from towerskel.core.budget import own_peak_mb
before = own_peak_mb()
if args["limit_gb"]:
    b = int(args["limit_gb"] * 1e9)
    resource.setrlimit(resource.RLIMIT_AS, (b, b))
row = {"nodes": raw.n_nodes, "beams": raw.n_edges, "vertices": sum(len(p) for p in raw.edge_paths),
       "points": 0 if cloud is None else len(cloud), "rss_before_mb": before}
t0, c0 = time.perf_counter(), time.process_time()
try:
    out = clean_lattice(raw, cloud, CleanParams())
    row.update(kept=out.meta["clean_stats"]["members_kept"], joints=out.meta["clean_stats"]["joints"])
except MemoryError as e:
    row.update(error="MemoryError: " + str(e)[:80])
except Exception as e:  # a refusal of the memory guard, reported like any other outcome
    row.update(error=f"{type(e).__name__}: {e}"[:160])
row.update(seconds=time.perf_counter() - t0, cpu=time.process_time() - c0)
row["peak_rss_mb"] = own_peak_mb()
print(json.dumps(row))
"""


def run_one(beams: int, seed: int, points_per_m: float, limit_gb: float) -> dict:
    args = json.dumps({"beams": beams, "seed": seed, "points_per_m": points_per_m, "limit_gb": limit_gb})
    p = subprocess.run([sys.executable, "-c", CHILD, args], capture_output=True, text=True)
    lines = p.stdout.strip().splitlines()
    if p.returncode != 0 or not lines:
        tail = (p.stderr.strip().splitlines() or ["no output"])[-1]
        return {"beams": beams, "error": f"child failed (status {p.returncode}): {tail[:160]}"}
    return json.loads(lines[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--beams", nargs="+", type=int, default=[1_000, 2_000, 5_000, 10_000, 15_000, 25_000, 50_000])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--points-per-m", type=float, default=40.0, help="cloud points per metre of path (0: no cloud)")
    ap.add_argument("--limit-gb", type=float, default=0.0, help="address-space limit of each run (0: none)")
    args = ap.parse_args(argv)
    head = ["beams", "nodes", "vertices", "points", "kept", "joints", "seconds", "cpu s", "RSS before MB", "peak RSS MB"]
    print("  ".join(f"{h:>13}" for h in head))
    for n in args.beams:
        r = run_one(n, args.seed, args.points_per_m, args.limit_gb)
        if "nodes" not in r:
            print(f"{n:>13}  {r['error']}", flush=True)
            continue
        vals = [r["beams"], r["nodes"], r["vertices"], r["points"], r.get("kept", "-"), r.get("joints", "-"),
                f"{r['seconds']:.2f}", f"{r['cpu']:.2f}", f"{r['rss_before_mb']:.0f}", f"{r['peak_rss_mb']:.0f}"]
        line = "  ".join(f"{v:>13}" for v in vals)
        print(line + (f"  {r['error']}" if "error" in r else ""), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
