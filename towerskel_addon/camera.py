"""A camera on the whole tower: orthographic, three-quarter view, framed to the TowerSkel objects.

``towerskel.frame_camera`` (panel *Display › Frame Camera on Tower*) makes or
moves the camera "TowerSkel camera" so that F12 shows the whole tower with a
little margin in the scene's render size; the batch script's picture
(``scripts/batch.py --render``) uses the same framing (:func:`frame_camera`)
and sets the render size to the tower's aspect.
"""

from __future__ import annotations

import bpy
import numpy as np

CAMERA = "TowerSkel camera"
#: from the tower's centre towards the camera: a three-quarter view from slightly above
DIRECTION = (1.0, -1.35, 0.45)
MARGIN = 1.08


def world_bounds(objs) -> tuple[np.ndarray, np.ndarray] | None:
    """Lower and upper corner of the objects' vertices in the scene frame, or None without vertices."""
    pts = []
    for o in objs:
        me = getattr(o, "data", None)
        n = len(me.vertices) if me is not None and hasattr(me, "vertices") else 0
        if n == 0:
            continue
        a = np.empty(n * 3, dtype=np.float32)
        me.attributes["position"].data.foreach_get("vector", a)
        a = a.reshape(-1, 3).astype(np.float64)
        lo, hi = a.min(axis=0), a.max(axis=0)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        m = np.array([list(r) for r in o.matrix_world], dtype=np.float64)
        pts.append(corners @ m[:3, :3].T + m[:3, 3])
    if not pts:
        return None
    allp = np.vstack(pts)
    return allp.min(axis=0), allp.max(axis=0)


def frame_camera(scene, objs, *, fit_resolution: int | None = None):
    """Make or move the orthographic camera :data:`CAMERA` onto the box of ``objs``; the scene's camera.

    ``fit_resolution``: also set the render size to the box's aspect, this many pixels along the longer
    side (the batch picture); None keeps the scene's render size and fits the box into it.
    Returns ``(camera object, metres per pixel)``."""
    from mathutils import Vector

    box = world_bounds(objs)
    if box is None:
        raise ValueError("nothing to frame: the objects have no vertices")
    lo, hi = box
    size = float(max((hi - lo).max(), 1e-3))
    centre = Vector(((lo + hi) / 2).tolist())
    direction = Vector(DIRECTION).normalized()
    cam = bpy.data.objects.get(CAMERA)
    if cam is None or cam.type != "CAMERA":
        cam = bpy.data.objects.new(CAMERA, bpy.data.cameras.new(CAMERA))
    if cam.name not in scene.collection.all_objects:
        scene.collection.objects.link(cam)
    data = cam.data
    data.type = "ORTHO"
    cam.location = centre + direction * (size * 3)
    cam.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    rot = cam.rotation_euler.to_matrix()
    right, up = rot.col[0], rot.col[1]
    corners = [Vector((x, y, z)) - centre for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    w = max(2 * max(abs(c.dot(right)) for c in corners), 1e-3)
    h = max(2 * max(abs(c.dot(up)) for c in corners), 1e-3)
    r = scene.render
    if fit_resolution:
        aspect = w / h
        r.resolution_x = fit_resolution if aspect >= 1 else max(320, int(fit_resolution * aspect) // 2 * 2)
        r.resolution_y = int(fit_resolution / aspect) // 2 * 2 if aspect >= 1 else fit_resolution
        r.resolution_percentage = 100
    px, py = r.resolution_x * r.pixel_aspect_x, r.resolution_y * r.pixel_aspect_y
    # Blender's ortho_scale spans the longer side of the frame: fit both the box's width and its height
    data.ortho_scale = MARGIN * (max(w, h * px / py) if px >= py else max(h, w * py / px))
    data.clip_start = size * 0.01
    data.clip_end = size * 10
    scene.camera = cam
    pixel = data.ortho_scale / max(r.resolution_x, r.resolution_y) / (r.resolution_percentage / 100.0)
    return cam, pixel


def tower_objects(context):
    """The TowerSkel clouds and lattices to frame: the active one's cloud and its lattices, else every
    visible TowerSkel object of the scene."""
    from . import cloud_object as co

    act = context.active_object
    cloud = act if co.is_cloud(act) else co.linked(act, "towerskel_cloud") if act is not None else None
    objs = [o for o in context.scene.objects if o.get("towerskel_kind") in ("cloud", "lattice")
            and o.visible_get()]
    if cloud is not None:
        mine = [o for o in objs if o == cloud or co.linked(o, "towerskel_cloud") == cloud]
        objs = mine or objs
    return objs


class TOWERSKEL_OT_frame_camera(bpy.types.Operator):
    """Point an orthographic camera at the whole tower (three-quarter view) and make it the scene's camera"""

    bl_idname = "towerskel.frame_camera"
    bl_label = "Frame Camera on Tower"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        objs = tower_objects(context)
        if not objs:
            self.report({"ERROR"}, "no TowerSkel cloud or lattice in the scene: import a point cloud first")
            return {"CANCELLED"}
        cam, pixel = frame_camera(context.scene, objs)
        self.report({"INFO"}, f"'{cam.name}' frames {len(objs)} object(s): {pixel * 100:.1f} cm per pixel at "
                              f"{context.scene.render.resolution_x} x {context.scene.render.resolution_y}")
        return {"FINISHED"}


classes = (TOWERSKEL_OT_frame_camera,)
