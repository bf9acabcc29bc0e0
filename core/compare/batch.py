"""Many comparisons at once: pairs of surveys on Dask (``towerskel compare --pairs FILE``).

The pairs file is CSV, one pair per line: ``earlier,later[,name]`` (paths
relative to the file's folder; ``#`` comments and blank lines skipped; a
first line ``earlier,later,...`` is a header).  Each pair is one task of
:func:`towerskel.core.fleet.run_fleet` (the same local cluster or scheduler
as ``towerskel batch``) running :func:`compare_task`: the whole comparison
(both surveys through the one job, the outputs into ``DIR/<name>/``); a
pair that fails (a bad file, two different towers) comes back as a row with
its one-line error and never stops the others.
"""

from __future__ import annotations

import csv
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import ParameterError

#: columns of the pairs' summary table
SUMMARY_COLUMNS = ["pair", "earlier", "later", "status", "error", "changes", "verdict", "joint_pairs",
                   "residual_rms_m", "seconds", "worker"]
SEP = "|"


@dataclass
class PairOptions:
    """What every comparison of a batch does."""

    params: object = None  # CompareParams
    force: bool = False
    html: bool = True


@dataclass
class Pair:
    earlier: str
    later: str
    name: str

    @property
    def source(self) -> str:
        """The pair as one string (a Dask task's source)."""
        return SEP.join((self.name, self.earlier, self.later))

    @classmethod
    def from_source(cls, source: str) -> "Pair":
        name, earlier, later = source.split(SEP)
        return cls(earlier, later, name)


def _one_file(a: str, b: str) -> bool:
    """Whether the paths ``a`` and ``b`` name one file or folder (the same path, or a link to it)."""
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them missing: said when its pair is compared
        return os.path.normpath(a) == os.path.normpath(b)


def read_pairs(path) -> list[Pair]:
    """The pairs of a pairs file (see the module doc); one-line errors naming the file and line."""
    from .survey import survey_name

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"cannot read the pairs file: {getattr(exc, 'strerror', None) or exc}", path) from None
    out, names = [], set()
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not cells or not any(cells) or cells[0].startswith("#"):
            continue
        if lineno == 1 and cells[0].lower() == "earlier":
            continue
        if len(cells) < 2 or not cells[0] or not cells[1] or len(cells) > 3:
            raise ParameterError(f"line {lineno}: expected earlier,later[,name], got {','.join(cells)!r}", path)
        e, l_ = (c if os.path.isabs(c) else os.fspath(path.parent / c) for c in cells[:2])
        if _one_file(e, l_):
            raise ParameterError(f"line {lineno}: earlier and later are this one file ({cells[0]}): a survey "
                                 "compared with itself shows no change whatever happened to the tower", path)
        name = cells[2] if len(cells) == 3 and cells[2] else f"{survey_name(e)}_vs_{survey_name(l_)}"
        if SEP in name or "/" in name:
            raise ParameterError(f"line {lineno}: the name {name!r} may not hold '{SEP}' or '/'", path)
        if name in names:
            raise ParameterError(f"line {lineno}: the name {name!r} is taken by an earlier pair (give a third "
                                 "column)", path)
        names.add(name)
        out.append(Pair(e, l_, name))
    if not out:
        raise ParameterError("the pairs file holds no pair", path)
    return out


def compare_task(source: str, outdir: str, options: PairOptions) -> dict:
    """One pair's whole comparison, as one Dask task: never raises for bad input, returns its summary row."""
    import socket

    from ..errors import TowerSkelError
    from ..export.outputs import OutputSet
    from .compare import compare_surveys
    from .outputs import output_paths, write_outputs
    from .survey import survey_name

    p = Pair.from_source(source)
    row = {c: None for c in SUMMARY_COLUMNS}
    row.update({"pair": p.name, "tower": p.name, "source": source, "earlier": p.earlier, "later": p.later,
                "status": "failed", "error": "", "worker": f"{socket.gethostname()}:{os.getpid()}"})
    t0 = time.perf_counter()
    try:
        na, nb = survey_name(p.earlier), survey_name(p.later)
        if na == nb:
            na, nb = f"{na}_earlier", f"{nb}_later"
        paths = output_paths(Path(outdir) / p.name, "compare", na, nb, html=options.html)
        outs = OutputSet(paths.values(), force=options.force, protect=(p.earlier, p.later))
        outs.check()
        # one process per pair: a Dask worker's pair runs its two surveys one after the other
        cmp = compare_surveys(p.earlier, p.later, replace(options.params, workers=1))
        outs.prepare()
        try:
            write_outputs(cmp, paths, figures=options.html)
        finally:
            outs.record()
        rep = cmp.report
        row.update({"status": "ok", "changes": rep["summary"]["changes"], "verdict": rep["summary"]["verdict"],
                    "joint_pairs": rep["alignment"]["joint_pairs"],
                    "residual_rms_m": round(rep["alignment"]["residual_rms_m"], 5),
                    "outputs": {k: os.fspath(v) for k, v in paths.items()}})
    except TowerSkelError as exc:
        row["error"] = str(exc)
    except MemoryError:
        row["error"] = f"{p.name}: out of memory on this worker"
    except Exception as exc:  # a bug: reported for this pair, the others go on
        row["error"] = f"{p.name}: internal error ({type(exc).__name__}: {exc})"
    row["seconds"] = round(time.perf_counter() - t0, 3)
    return row


@dataclass
class PairsResult:
    rows: list = field(default_factory=list)
    seconds: float = 0.0
    workers: int = 0


def run_pairs(pairs: list[Pair], outdir, options: PairOptions, workers: int = 2, scheduler: str | None = None,
              memory_limit: str = "4GB", retries: int = 1, on_result=None) -> PairsResult:
    """Every pair as one task on Dask (:func:`towerskel.core.fleet.run_fleet` with :func:`compare_task`)."""
    from ..fleet import run_fleet

    res = run_fleet([p.source for p in pairs], outdir, options, workers=workers, scheduler=scheduler,
                    memory_limit=memory_limit, retries=retries, on_result=on_result, task=compare_task)
    for r in res.rows:  # a task whose worker died comes back as a fleet row
        if r.get("pair") is None and r.get("source"):
            p = Pair.from_source(r["source"])
            r.update({"pair": p.name, "earlier": p.earlier, "later": p.later})
    return PairsResult(rows=res.rows, seconds=res.seconds, workers=res.workers)


def write_pairs_summary(result: PairsResult, csv_path, json_path=None) -> list:
    from ..export.tables import write_csv
    from ..report import write_json_report

    written = [write_csv(csv_path, SUMMARY_COLUMNS, result.rows)]
    if json_path is not None:
        written.append(write_json_report({"pairs": result.rows, "seconds": result.seconds,
                                          "workers": result.workers}, json_path))
    return written
