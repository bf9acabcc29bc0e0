"""The cloud object: a mesh of vertices at a local origin, shown as points.

Blender stores coordinates in float32, which at national-grid coordinates
(10^5..10^6 m) loses decimetres.  The cloud therefore sits at the local origin
chosen by the core (``PointCloud.offset``) and the offset is kept on the
object in float64 (ID property ``towerskel_offset``, three doubles).  The
object also keeps the source path and read options, so the pipeline can
re-read every point at full precision even when the display is thinned.
"""

from __future__ import annotations

import os

import bpy
import numpy as np

from ..core.cloud import PointCloud
from ..core.errors import InputFileError, TowerSkelError
from . import display

KIND_KEY = "towerskel_kind"
OFFSET_KEY = "towerskel_offset"
#: the scene's shared local origin (float64, 3 numbers): the offset of the first cloud imported
ORIGIN_KEY = "towerskel_origin"
#: a cloud shares the scene's origin when its points lie within this distance of it (m): float32
#: keeps 0.25 mm there (the pipeline re-reads the file in float64 anyway)
SHARE_ORIGIN_WITHIN = 2000.0


def parse_classes(text: str) -> list[int] | None:
    """"1, 6" -> [1, 6]; "" -> None (keep every point)."""
    text = (text or "").strip()
    if not text:
        return None
    try:
        out = [int(t) for t in text.replace(";", ",").split(",") if t.strip()]
    except ValueError:
        raise TowerSkelError(f"class filter {text!r}: expected comma-separated integers such as 1,6") from None
    if any(c < 0 or c > 255 for c in out):
        raise TowerSkelError(f"class filter {text!r}: classification codes are 0..255")
    return out or None


def read_cloud_file(path: str, classes: list[int] | None, units: str | None = None) -> PointCloud:
    """The core's reader (every format it knows), with a clear error for a missing file.

    ``units``: the file's length unit (``towerskel.core.units``), None: what a LAS file's CRS says."""
    from ..core.io import read_cloud

    if not os.path.exists(path):
        raise InputFileError("file not found", path)
    return read_cloud(path, classes=classes, units=units)


def object_units(obj) -> str | None:
    """The length unit a cloud object's file was read with (None: the file's own, or metres)."""
    return obj.get("towerskel_units") or None


def get_offset(obj) -> np.ndarray:
    """The object's float64 offset (global = local + offset).

    A TowerSkel cloud or lattice always has one; if it was deleted or damaged
    (e.g. in Custom Properties) its coordinates cannot be put back into the
    real world, so that is an error, never a silent zero. Other objects: zero.
    """
    v = obj.get(OFFSET_KEY)
    kind = obj.get(KIND_KEY)
    if v is None and kind not in ("cloud", "lattice"):
        return np.zeros(3)
    try:
        off = np.array([float(x) for x in v], dtype=np.float64)
        if off.shape != (3,) or not np.all(np.isfinite(off)):
            raise ValueError
    except (TypeError, ValueError):
        raise TowerSkelError(f"{kind or 'object'} '{obj.name}' has lost its '{OFFSET_KEY}' property (its georeferencing "
                             "offset, three numbers) or it is damaged: its real-world position is unknown. Restore "
                             "it in Object Properties > Custom Properties (Undo), or import and run again") from None
    return off


def set_offset(obj, offset) -> None:
    obj[OFFSET_KEY] = [float(x) for x in np.asarray(offset, dtype=np.float64).reshape(3)]


def scene_origin(scene, cloud: PointCloud) -> tuple[np.ndarray, str]:
    """``(offset, note)`` for a cloud imported into ``scene``: the scene's shared origin -- the offset of
    the first TowerSkel cloud imported, while a TowerSkel object still uses it -- so that clouds of one
    site keep their true relative positions (two towers 60 m apart stand 60 m apart), each still at its
    real coordinates (global = local + offset, float64).  A cloud farther than
    :data:`SHARE_ORIGIN_WITHIN` from it keeps its own origin (float32 would lose its millimetres), and
    ``note`` says so; the first cloud of a scene makes its own offset the scene's origin."""
    own = np.asarray(cloud.offset, dtype=np.float64)
    origin = scene.get(ORIGIN_KEY)
    try:
        origin = np.array([float(v) for v in origin], dtype=np.float64) if origin is not None else None
        if origin is not None and (origin.shape != (3,) or not np.all(np.isfinite(origin))):
            origin = None
    except (TypeError, ValueError):
        origin = None
    if origin is not None:
        in_use = False
        for obj in scene.objects:
            if obj.get(KIND_KEY) in ("cloud", "lattice") and obj.get(OFFSET_KEY) is not None:
                try:
                    in_use = np.array_equal(get_offset(obj), origin)
                except TowerSkelError:
                    continue
                if in_use:
                    break
        if not in_use:
            origin = None
    if origin is None:
        scene[ORIGIN_KEY] = [float(v) for v in own]
        return own, ""
    if len(cloud.xyz):
        lo, hi = cloud.xyz.min(axis=0) + own - origin, cloud.xyz.max(axis=0) + own - origin
        far = float(max(np.abs(lo).max(), np.abs(hi).max()))
    else:
        far = float(np.abs(own - origin).max())
    if far > SHARE_ORIGIN_WITHIN:
        return own, (f"{far / 1000:.1f} km from the scene's origin (the first cloud's): kept at its own local "
                     "origin, so it is drawn over the others (its exports are at its real coordinates); import "
                     "a cloud of another site into a scene of its own")
    return origin, ""


def display_height(obj) -> float | None:
    """The tower height kept on a cloud object at import (m), or None."""
    v = obj.get("towerskel_height") if obj is not None else None
    return float(v) if isinstance(v, (int, float)) and v > 0 else None


def scene_display_sizes(scene, prefer=None) -> dict | None:
    """Display sizes (``display_sizes.display_sizes``) from ``prefer`` if it is a cloud, else from the cloud
    of the scene imported last; None without a cloud that kept its size."""
    from .display_sizes import display_sizes

    clouds = [o for o in scene.objects if is_cloud(o) and display_height(o)]
    if prefer is not None and not is_cloud(prefer) and linked(prefer, "towerskel_cloud") in clouds:
        prefer = linked(prefer, "towerskel_cloud")
    obj = prefer if prefer in clouds else max(clouds, key=lambda o: o.get("towerskel_imported", 0), default=None)
    if obj is None:
        return None
    spacing = obj.get("towerskel_spacing")
    return display_sizes(display_height(obj), float(spacing) if spacing else None)


def is_cloud(obj) -> bool:
    return obj is not None and obj.type == "MESH" and obj.get(KIND_KEY) == "cloud"


def set_link(obj, key: str, target) -> None:
    """``obj[key]`` points at the object ``target`` (an ID pointer: it follows renames), or is removed."""
    if target is None:
        if key in obj:
            del obj[key]
        return
    obj[key] = target


def linked(obj, key: str):
    """The object ``obj[key]`` points at, or None; an object name (files of earlier versions) is looked up."""
    if obj is None:
        return None
    value = obj.get(key)
    if isinstance(value, bpy.types.Object):
        return value
    if isinstance(value, str) and value:
        return bpy.data.objects.get(value)
    return None


def thin_indices(n: int, max_points: int) -> np.ndarray | None:
    """Evenly spread, reproducible subset of at most ``max_points`` of ``n`` (None: keep all)."""
    if max_points <= 0 or n <= max_points:
        return None
    rng = np.random.default_rng(0)
    return np.sort(rng.choice(n, size=max_points, replace=False))


def create_cloud_object(context, cloud: PointCloud, name: str, *, display_max_points: int = 0,
                        point_radius: float = 0.01, source: str = "", classes: list[int] | None = None,
                        units: str | None = None):
    """Mesh object holding the (optionally thinned) points; all arrays set in bulk."""
    pick = thin_indices(len(cloud), display_max_points)
    xyz = cloud.xyz if pick is None else cloud.xyz[pick]
    colors = cloud.colors if pick is None or cloud.colors is None else cloud.colors[pick]
    me = bpy.data.meshes.new(name)
    n = len(xyz)
    me.vertices.add(n)
    me.attributes["position"].data.foreach_set("vector", np.ascontiguousarray(xyz, dtype=np.float32).ravel())
    if colors is not None and len(colors) == n:
        col = me.color_attributes.new("Col", "BYTE_COLOR", "POINT")
        rgba = np.empty((n, 4), dtype=np.float32)
        c = np.asarray(colors)
        rgba[:, :3] = c[:, :3] / (65535.0 if c.dtype == np.uint16 or c.max(initial=0) > 255 else 255.0)
        rgba[:, 3] = 1.0
        # byte colours take sRGB floats
        col.data.foreach_set("color_srgb", rgba.ravel())
    if cloud.classification is not None and len(cloud.classification) == len(cloud.xyz):
        cl = cloud.classification if pick is None else cloud.classification[pick]
        attr = me.attributes.new("classification", "INT", "POINT")
        attr.data.foreach_set("value", np.ascontiguousarray(cl, dtype=np.int32))
    me.update()
    obj = bpy.data.objects.new(name, me)
    obj[KIND_KEY] = "cloud"
    set_offset(obj, cloud.offset)
    obj["towerskel_source"] = os.path.abspath(source) if source else ""
    obj["towerskel_classes"] = ",".join(str(c) for c in classes) if classes else ""
    obj["towerskel_units"] = units or ""  # re-read with the same unit (empty: the file's own)
    obj["towerskel_points_total"] = int(len(cloud))
    obj["towerskel_points_shown"] = int(n)
    if cloud.crs:
        obj["towerskel_crs"] = str(cloud.crs)
    mat = display.cloud_material(colors is not None)
    me.materials.append(mat)
    display.add_points_modifier(obj, point_radius, mat)
    context.collection.objects.link(obj)
    return obj


class MeshData:
    """The object's mesh as plain data, also in Edit Mode (where attributes live in the BMesh)."""

    def __init__(self, obj, sync: bool = True):
        self.copy = None
        if obj.mode == "EDIT":
            if sync:
                obj.update_from_editmode()
            self.copy = obj.data.copy()  # a copy is not in Edit Mode: its attributes are readable
        self.me = self.copy if self.copy is not None else obj.data

    def __enter__(self):
        return self.me

    def __exit__(self, *exc):
        if self.copy is not None:
            bpy.data.meshes.remove(self.copy)



def cloud_from_object(obj, source: str = "FILE") -> PointCloud:
    """Points for the pipeline: re-read the file (full precision) or take the mesh vertices."""
    offset = get_offset(obj)
    path = obj.get("towerskel_source", "")
    if source == "FILE" and path:
        classes = parse_classes(obj.get("towerskel_classes", ""))
        cloud = read_cloud_file(bpy.path.abspath(path), classes, object_units(obj)).rebased(offset)  # object's origin
        return _apply_transform(obj, cloud)
    with MeshData(obj) as me:
        n = len(me.vertices)
        xyz = np.empty(n * 3, dtype=np.float32)
        me.attributes["position"].data.foreach_get("vector", xyz)
    cloud = PointCloud(xyz=xyz.reshape(-1, 3).astype(np.float64), offset=offset, source=obj.name)
    return _apply_transform(obj, cloud)


def matrix_world64(obj) -> np.ndarray:
    return np.array([list(row) for row in obj.matrix_world], dtype=np.float64)


def _apply_transform(obj, cloud: PointCloud) -> PointCloud:
    """Points in the scene's frame (object moved/rotated by the user), still local to the offset."""
    m = matrix_world64(obj)
    if np.allclose(m, np.eye(4), rtol=0, atol=0):
        return cloud
    cloud.xyz = cloud.xyz @ m[:3, :3].T + m[:3, 3]
    return cloud
