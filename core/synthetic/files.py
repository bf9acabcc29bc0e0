"""The default tower in memory and on disk (cloud PLY + ground-truth lattice)."""

from __future__ import annotations

import json
import time
from pathlib import Path

from ..atomic_write import atomic_output
from ..cloud import PointCloud
from ..errors import InputFileError, ParameterError
from ..lattice import Lattice
from .presets import get_preset
from .sampling import sample_cloud
from .tower import MEMBER_META_KEYS, TowerSpec, build_tower

#: Points in the case study's cloud.
CASE_STUDY_POINTS = 6_200_000


def _spec(spec) -> tuple[str, TowerSpec]:
    if spec is None:
        return "default", get_preset("default")
    if isinstance(spec, TowerSpec):
        return "custom", spec
    if isinstance(spec, str):
        return spec, get_preset(spec)
    raise ParameterError(f"spec must be a preset name or a TowerSpec, not {type(spec).__name__}")


def default_tower(n_points: int = CASE_STUDY_POINTS, seed: int = 0, spec="default", **cloud_options) -> tuple[PointCloud, Lattice]:
    """The case-study tower (or another preset / spec): its sampled cloud and its ground truth."""
    _, s = _spec(spec)
    truth = build_tower(s)
    cloud = sample_cloud(truth, n_points, seed=seed, **cloud_options)
    return cloud, truth


def truth_for_file(truth: Lattice) -> Lattice:
    """A copy of ``truth`` without the per-member meta lists and the appliances (kept out of the file header;
    the appliances go to ``NAME_appliances.json``)."""
    meta = {k: v for k, v in truth.meta.items() if k not in MEMBER_META_KEYS + ("appliances",)}
    return Lattice(truth.nodes, truth.edges, truth.offset, truth.node_points, truth.node_kind, truth.edge_paths,
                   truth.edge_voxels, truth.edge_class, meta)


def write_tower(out_dir, spec="default", n_points: int = CASE_STUDY_POINTS, seed: int = 0, dxf: bool = True,
                name: str = "tower", preset_name: str | None = None, **cloud_options) -> dict:
    """Generate a tower and write it to ``out_dir``.

    Files: ``<name>.ply`` (binary PLY, global double coordinates),
    ``<name>_truth.txt`` (lattice text format, class column = member class),
    ``<name>_truth.dxf`` (when ``dxf`` and the DXF writer is available) and
    ``<name>.json`` (the spec, the options, counts and timings).  Returns
    ``dict(cloud=Path, truth=Path, truth_dxf=Path|None, info=Path, seconds=dict)``.
    """
    from ..export.text_format import write_lattice_text
    from ..io import write_ply

    preset, s = _spec(spec)
    preset = preset_name or preset
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputFileError(f"cannot create the output folder: {exc.strerror or exc}", out) from None
    seconds = {}
    t0 = time.perf_counter()
    truth = build_tower(s)
    seconds["build"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cloud = sample_cloud(truth, n_points, seed=seed, source=f"synthetic tower '{preset}' seed {seed}", **cloud_options)
    seconds["sample"] = time.perf_counter() - t0

    cloud_path = out / f"{name}.ply"
    truth_path = out / f"{name}_truth.txt"
    t0 = time.perf_counter()
    write_ply(cloud_path, cloud)
    seconds["write_cloud"] = time.perf_counter() - t0
    header = {"source": "towerskel generate", "preset": preset, "seed": int(seed), "n_points": int(n_points),
              "cloud_options": dict(cloud_options)}
    write_lattice_text(truth_for_file(truth), truth_path, header=header)
    dxf_path = None
    if dxf:
        try:
            from ..export.dxf import write_dxf
        except ImportError:
            write_dxf = None
        if write_dxf is not None:
            dxf_path = out / f"{name}_truth.dxf"
            write_dxf(truth, dxf_path)
    appliances_path = None
    if has_appliances(s):
        from .appliances import write_appliance_truth

        appliances_path = write_appliance_truth(truth, out / f"{name}_appliances.json")
    info_path = out / f"{name}.json"
    items = truth.meta["member_item"]
    info = {
        "preset": preset, "seed": int(seed), "n_points": int(n_points), "cloud_options": dict(cloud_options),
        "spec": s.to_dict(), "cloud_offset": cloud.offset.tolist(), "truth_offset": truth.offset.tolist(),
        "members": len(items), "nodes": truth.n_nodes,
        "members_by_item": {i: items.count(i) for i in sorted(set(items))},
        "inspection_truth": truth.meta.get("inspection_truth"),
        "files": {"cloud": cloud_path.name, "truth": truth_path.name, "truth_dxf": dxf_path.name if dxf_path else None,
                  **({"appliances": appliances_path.name} if appliances_path else {})},
        "seconds": seconds,
    }
    text = json.dumps(info, indent=2) + "\n"
    with atomic_output(info_path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return dict(cloud=cloud_path, truth=truth_path, truth_dxf=dxf_path, info=info_path, seconds=seconds,
                truth_lattice=truth, n_points=len(cloud), appliances=appliances_path)


def has_appliances(spec: TowerSpec) -> bool:
    """Whether the tower of ``spec`` carries appliances (a layout, or panels on its own arms): then
    :func:`write_tower` writes ``NAME_appliances.json``."""
    arms = spec.pole and spec.arms and 0 < spec.arm_height < spec.pole_length and spec.pole_length > 0
    return bool(spec.appliances or arms)
