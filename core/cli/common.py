"""Helpers shared by the ``run``, ``sweep``, ``stats`` and ``demo`` sub-commands.

(Not a sub-command itself: only ``cmd_*.py`` modules are discovered.)
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import InputFileError, ParameterError
from .console import ConsoleProgress, format_table

UNITS_NOTE = """\
units: lengths in metres (real-world coordinates of the input); the threshold
is in points per voxel; the minimum branch length is in skeleton voxels."""


# ----------------------------------------------------------------- arguments
def number(text: str) -> float:
    """argparse type: any number (range checks happen in the command, as one-line errors)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def check_resolutions(values) -> list[float]:
    from ..voxels import check_resolution

    return [check_resolution(v) for v in values]


def check_thresholds(values) -> list[int]:
    from ..voxels import check_threshold

    return [check_threshold(v) for v in values]


def check_min_branch(value) -> int:
    if value is None:
        return 0
    if value < 0 or value != int(value):
        raise ParameterError(f"--min-branch must be a whole number of voxels >= 0, got {value:g}")
    return int(value)


def add_cloud_argument(parser) -> None:
    parser.add_argument("cloud", metavar="CLOUD",
                        help="point cloud: .ply .las .laz .xyz .txt .csv .pts .npy, or a COLMAP model/workspace folder")
    parser.add_argument("--classes", metavar="CODE", type=int, nargs="+",
                        help="keep only points of these classification codes (LAS/LAZ), e.g. --classes 15 for pylons")


def add_output_arguments(parser, default_hint: str) -> None:
    parser.add_argument("-o", "--outdir", metavar="DIR", help=f"output folder (default: {default_hint})")
    parser.add_argument("--force", action="store_true",
                        help="overwrite existing output files even if edited by hand or not written by towerskel")


def add_quiet_argument(parser) -> None:
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress display on stderr")


def cloud_stem(path) -> str:
    p = Path(os.fspath(path))
    stem = p.name if p.is_dir() else p.stem
    return stem or "cloud"


def default_outdir(cloud_path) -> Path:
    return Path(f"{cloud_stem(cloud_path)}_towerskel")


# ----------------------------------------------------------------- input
def read_input(args, progress) -> Any:
    from ..io import read_cloud

    with progress.step("read"):
        cloud = read_cloud(args.cloud, classes=args.classes)
    return cloud


def describe_cloud(cloud) -> str:
    off = cloud.offset
    text = f"{cloud.source or 'cloud'}: {len(cloud):,} points"
    if cloud.dropped_nonfinite:
        text += f" ({cloud.dropped_nonfinite:,} with NaN/inf coordinates dropped)"
    if any(off):
        text += f", local offset {off[0]:.3f} {off[1]:.3f} {off[2]:.3f} m"
    if cloud.crs:
        text += f", {cloud.crs}"
    return text


def make_progress(args) -> ConsoleProgress:
    return ConsoleProgress(quiet=getattr(args, "quiet", False))


# ----------------------------------------------------------------- tables
def as_dict(obj) -> dict:
    """A stats object (dict, dataclass, or anything with as_dict()) as a plain dict."""
    if obj is None:
        return {}
    if isinstance(obj, dict):
        return dict(obj)
    if hasattr(obj, "as_dict"):
        return dict(obj.as_dict())
    if dataclasses.is_dataclass(obj):
        return dataclasses.asdict(obj)
    return dict(vars(obj))


def _dims_text(row: dict) -> str:
    d = row.get("dims")
    if d is None:
        return row.get("dims_text", "")
    return "x".join(str(int(v)) for v in d)


VOXEL_HEADERS = ["resolution m", "dims X x Y x Z", "active voxels", "mean pts/voxel", "max pts/voxel"]
VOXEL_CSV = ["resolution", "nx", "ny", "nz", "active_voxels", "mean_points_per_voxel", "max_points_per_voxel"]
COUNT_COLUMNS = [
    ("resolution", "resolution m"),
    ("threshold", "threshold"),
    ("accepted_points", "accepted points"),
    ("rejected_points", "rejected points"),
    ("nodes", "nodes"),
    ("beams", "beams"),
]


def voxel_row(stats) -> dict:
    d = as_dict(stats)
    dims = [int(v) for v in d.get("dims", (0, 0, 0))]
    return {
        "resolution": float(d.get("resolution")),
        "dims": _dims_text(d),
        "nx": dims[0], "ny": dims[1], "nz": dims[2],
        "active_voxels": int(d.get("active_voxels", 0)),
        "mean_points_per_voxel": float(d.get("mean_points_per_voxel", 0.0)),
        "max_points_per_voxel": int(d.get("max_points_per_voxel", 0)),
    }


def count_row(row) -> dict:
    d = as_dict(row)
    return {
        "resolution": float(d.get("resolution")),
        "threshold": int(d.get("threshold")),
        "accepted_points": int(d.get("accepted_points", 0)),
        "rejected_points": int(d.get("rejected_points", 0)),
        "nodes": int(d.get("nodes", 0)),
        "beams": int(d.get("beams", d.get("edges", 0))),
    }


def voxel_table(rows: list[dict]) -> str:
    return format_table(VOXEL_HEADERS,
                        [[_fmt_res(r["resolution"]), r["dims"], r["active_voxels"], round(r["mean_points_per_voxel"], 2),
                          r["max_points_per_voxel"]] for r in rows])


def count_table(rows: list[dict]) -> str:
    return format_table([h for _, h in COUNT_COLUMNS],
                        [[_fmt_res(r["resolution"]), r["threshold"], r["accepted_points"], r["rejected_points"],
                          r["nodes"], r["beams"]] for r in rows])


def _fmt_res(r: float) -> str:
    return f"{r:g}"


def write_csv(path: Path, columns: list[str], rows: list[dict]) -> Path:
    tmp = path.with_name(path.name + ".part")
    try:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(columns)
            for r in rows:
                w.writerow([_csv_cell(r[c]) for c in columns])
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _csv_cell(v):
    return repr(v) if isinstance(v, float) else v


def out(text: str = "") -> None:
    """Results go to stdout."""
    print(text, file=sys.stdout, flush=True)


def warn(text: str) -> None:
    print(f"warning: {text}", file=sys.stderr, flush=True)


def check_cloud_path(path) -> None:
    """Fail fast (before any work) on a missing input."""
    if not os.path.exists(os.fspath(path)):
        raise InputFileError("file not found", path)


def elapsed(t0: float) -> float:
    return time.perf_counter() - t0

