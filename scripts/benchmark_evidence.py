"""The evidence per member (towerskel.core.evidence) on the default drone tower, airborne pylons and the AHN
pylon: the tolerance, the figures, the inferred members and what the evidence costs in the job.

Each cloud goes through the job as ``towerskel run CLOUD --clean`` does (automatic parameters, no outputs);
the table gives the tolerance the job chose, median support, the share of the lattice's length backed by
points, body coverage, the inferred members by origin, and the seconds of the job's ``evidence`` stage
beside the job's total (the ratio is what to compare: timings on a shared machine are noisy).  The
evidence is then measured again ``--repeat`` times on the same lattice (its median: ``again s``).

    .venv/bin/python scripts/benchmark_evidence.py                       # the three clouds below
    .venv/bin/python scripts/benchmark_evidence.py --clouds my.laz --classes 15

Default clouds: the default tower (``towerskel generate``, 6.2 M points) and the airborne pylons
``donau`` / ``barrel`` (``towerskel generate --pylon``, class 15 kept) generated into a temporary folder,
and ``../shared/data/ahn_transmission_corridor/pylon_07CZ2_14.laz`` when that folder is there.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
AHN = ROOT.parent / "shared" / "data" / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz"


def _generated(tmp: Path) -> list[tuple[str, Path, list | None]]:
    from towerskel.core.cli import main

    out = []
    main(["generate", "-o", str(tmp / "tower"), "-q", "--no-dxf"])
    out.append(("default tower", tmp / "tower" / "tower.ply", None))
    for kind in ("donau", "barrel"):
        main(["generate", "--pylon", kind, "-o", str(tmp / kind), "-q", "--no-dxf"])
        out.append((f"{kind} pylon (airborne)", tmp / kind / "pylon.laz", [15]))
    return out


def one(name: str, path: Path, classes, repeat: int) -> dict:
    from towerskel.core.evidence import attach_evidence
    from towerskel.core.job import JobSpec, run_job

    t0 = time.perf_counter()
    job = run_job(JobSpec(cloud=str(path), classes=classes, clean=True))
    total = time.perf_counter() - t0
    ev = job.report["evidence"]
    again = []
    for _ in range(repeat):
        t = time.perf_counter()
        attach_evidence(job.clean, job.cloud if ev["points_total"] == job.cloud.n_total else job.cloud,
                        ev["tolerance_m"], spacing=job.auto.measurements.get("spacing") if job.auto else None)
        again.append(time.perf_counter() - t)
    inferred = {o: n for o, n in ev["origins"].items() if o != "measured"}
    return {"cloud": name, "points": job.cloud.n_total, "regime": job.auto.regime if job.auto else "given",
            "stage": job.clean.meta.get("stage") or "voxel clean", "tol": ev["tolerance_m"],
            "members": ev["members"], "median": ev["median_support"], "backed": ev["length_supported_share"],
            "body": ev["body_coverage"], "inferred": ev["inferred"]["count"],
            "why": ", ".join(f"{n} {o}" for o, n in sorted(inferred.items(), key=lambda kv: -kv[1])) or "-",
            "ev_s": job.timings.get("evidence", float("nan")), "total_s": total,
            "again_s": statistics.median(again) if again else float("nan"), "examined": ev["points"]}


COLUMNS = [("cloud", "{}"), ("points", "{:,}"), ("regime", "{}"), ("stage", "{}"), ("tol", "{:.3f}"),
           ("members", "{}"), ("median", "{:.3f}"), ("backed", "{:.3f}"), ("body", "{:.3f}"),
           ("inferred", "{}"), ("why", "{}"), ("examined", "{:,}"), ("ev_s", "{:.3f}"), ("again_s", "{:.3f}"),
           ("total_s", "{:.2f}")]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clouds", nargs="+", type=Path, help="clouds to measure instead of the default set")
    ap.add_argument("--classes", nargs="+", type=int, help="with --clouds: LAS classes to keep")
    ap.add_argument("--repeat", type=int, default=3, help="the evidence measured again this many times (median)")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        if args.clouds:
            cases = [(p.name, p, args.classes) for p in args.clouds]
        else:
            cases = _generated(Path(tmp))
            if AHN.is_file():
                cases.append(("AHN pylon 07CZ2_14 (real)", AHN, None))
            else:
                print(f"(the AHN pylon is not here: {AHN})", file=sys.stderr)
        for name, path, classes in cases:
            rows.append(one(name, path, classes, args.repeat))
    head = [c for c, _ in COLUMNS]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(fmt.format(r[c]) for c, fmt in COLUMNS) + " |")
    print("\ntol: the evidence tolerance (m); median: median support; backed: share of the lattice's length with "
          "points within tol; body: body coverage; ev_s: the job's evidence stage (s); again_s: the evidence "
          "measured again on the same lattice (median, s); total_s: the whole job (s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
