#!/usr/bin/env python3
"""One ``towerskel run`` command from two source trees, as pairs of fresh processes in turn.

    .venv/bin/python scripts/benchmark_pairs.py --cloud tower.ply --code AFTER --compare BEFORE --pairs 8
    .venv/bin/python scripts/benchmark_pairs.py --cloud tower.ply --code AFTER --compare BEFORE -- -r 0.05 -t 20 --clean --no-plots

Each pair is a process of each tree (``PYTHONPATH`` to a folder holding a ``towerskel`` package, e.g. a
``git archive`` unpacked as ``FOLDER/towerskel``; no ``--code``: this tree), started one after the other
under ``/usr/bin/time -v``, the tree that goes first alternating pair by pair; one untimed pair first fills
the bytecode cache (under ``--workdir``, nothing written into the source trees).  The command is
``towerskel run CLOUD ARGS -o OUT -q`` (ARGS after ``--``; default ``--clean``: the default run).  Printed:
each tree's median wall seconds, CPU seconds (user + system, every thread), peak memory and minor page faults
(fresh memory; with transparent huge pages one fault may be 2 MB), the ratio of
the medians, and the median of the pairs' own ratios -- on a machine other jobs keep busy, the pairs see the
same load and the CPU seconds move less than the wall-clock ones.  The two trees' outputs are compared
(lattice text and DXF files but for dates, handles and seconds; the JSON reports but for seconds and paths).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

_TIME = {"wall": re.compile(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (?:(\d+):)?(\d+):([\d.]+)"),
         "user": re.compile(r"User time \(seconds\): ([\d.]+)"),
         "sys": re.compile(r"System time \(seconds\): ([\d.]+)"),
         "peak": re.compile(r"Maximum resident set size \(kbytes\): (\d+)"),
         "minor": re.compile(r"Minor \(reclaiming a frame\) page faults: (\d+)")}


def _env(code: str | None, workdir: Path) -> dict:
    env = dict(os.environ)
    if code:
        env["PYTHONPATH"] = code + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = str(workdir / "pycache")
    return env


def one(env: dict, cloud: str, args: list[str], out: str) -> dict:
    cmd = ["/usr/bin/time", "-v", sys.executable, "-m", "towerskel", "run", cloud, *args, "-o", out, "-q"]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if p.returncode:
        sys.stderr.write(p.stderr)
        raise SystemExit(f"failed: {' '.join(cmd)}")
    m = {k: rx.search(p.stderr) for k, rx in _TIME.items()}
    h, mi, s = m["wall"].groups()
    return {"wall": int(h or 0) * 3600 + int(mi) * 60 + float(s),
            "cpu": float(m["user"].group(1)) + float(m["sys"].group(1)), "peak": int(m["peak"].group(1)) / 1024,
            "minor": int(m["minor"].group(1))}


_VOLATILE = re.compile(r"^\s*(24\d{5}\.\d+|\{?[0-9A-F]{8}-[0-9A-F]{4}-.*)\s*$"  # DXF dates and handles
                       r"|.*\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d")  # a writer's stamp


def _text(path: Path) -> list[str]:
    return [ln for ln in path.read_text(errors="replace").splitlines()
            if not _VOLATILE.match(ln) and "seconds" not in ln and "timings" not in ln]


def _scrub(o):
    if isinstance(o, dict):
        return {k: _scrub(v) for k, v in o.items()
                if not any(w in k for w in ("seconds", "timings", "time", "date", "path", "written", "source", "outputs"))}
    if isinstance(o, list):
        return [_scrub(v) for v in o]
    return o


def same_outputs(a: Path, b: Path) -> list[str]:
    """The files of ``a`` that differ in ``b`` (volatile parts left out)."""
    differ = []
    for f in sorted(a.iterdir()):
        g = b / f.name
        if f.name.startswith("."):
            continue
        if not g.exists():
            differ.append(f.name + " (missing)")
        elif f.suffix == ".json":
            if _scrub(json.loads(f.read_text())) != _scrub(json.loads(g.read_text())):
                differ.append(f.name)
        elif f.suffix in (".txt", ".dxf"):
            if _text(f) != _text(g):
                differ.append(f.name)
        elif f.read_bytes() != g.read_bytes():
            differ.append(f.name)
    return differ


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cloud", required=True)
    ap.add_argument("--code", help="folder holding the towerskel package to time (default: this tree)")
    ap.add_argument("--compare", required=True, help="folder holding the other towerskel package")
    ap.add_argument("--pairs", type=int, default=8)
    ap.add_argument("--workdir", default=os.path.join(tempfile.gettempdir(), "towerskel_pairs"))
    ap.add_argument("run_args", nargs="*", help="after --: the run's options (default --clean)")
    a = ap.parse_args(argv)
    args = a.run_args or ["--clean"]
    workdir = Path(a.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    envs = {"code": _env(a.code, workdir), "compare": _env(a.compare, workdir)}
    rows = {"code": [], "compare": []}
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(dir=workdir) as out:
        outs = {k: os.path.join(out, k) for k in envs}
        for k in envs:  # untimed: the bytecode cache
            one(envs[k], a.cloud, args, outs[k])
        for i in range(a.pairs):
            for k in (("code", "compare") if i % 2 == 0 else ("compare", "code")):
                rows[k].append(one(envs[k], a.cloud, args, outs[k]))
        differ = same_outputs(Path(outs["compare"]), Path(outs["code"]))
    load1 = os.getloadavg()
    print(f"towerskel run {a.cloud} {' '.join(args)}: {a.pairs} pairs of fresh processes in turn, "
          f"load {load0[0]:.1f} before, {load1[0]:.1f} after")
    print(f"{'tree':<10} {'wall s (median)':>16} {'CPU s (median)':>15} {'peak MB (median)':>17} {'minor faults':>13}")
    med = {k: {m: statistics.median(r[m] for r in rows[k]) for m in ("wall", "cpu", "peak", "minor")} for k in rows}
    for k, label in (("compare", "compare"), ("code", "code")):
        print(f"{label:<10} {med[k]['wall']:>16.3f} {med[k]['cpu']:>15.3f} {med[k]['peak']:>17.0f} {med[k]['minor']:>13.0f}")
    pw = statistics.median(c["wall"] / o["wall"] for c, o in zip(rows["code"], rows["compare"]))
    pc = statistics.median(c["cpu"] / o["cpu"] for c, o in zip(rows["code"], rows["compare"]))
    print(f"code / compare: wall {med['code']['wall'] / med['compare']['wall']:.3f} (pairs' median {pw:.3f}), "
          f"CPU {med['code']['cpu'] / med['compare']['cpu']:.3f} (pairs' median {pc:.3f})")
    print("outputs: " + ("the same" if not differ else "differ: " + ", ".join(differ)))
    return 0 if not differ else 1


if __name__ == "__main__":
    raise SystemExit(main())
