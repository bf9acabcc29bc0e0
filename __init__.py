"""TowerSkel: point cloud of a steel lattice tower -> lattice of nodes and beams.

This folder is both the Blender extension (``blender_manifest.toml`` sits
beside this file) and, outside Blender, the Python package ``towerskel``.
Only ``towerskel_addon`` imports ``bpy``; it is imported lazily here so that
``import towerskel.core`` works in plain Python.
"""


def register():
    from .towerskel_addon import register as _register

    _register()


def unregister():
    from .towerskel_addon import unregister as _unregister

    _unregister()
