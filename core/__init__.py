"""TowerSkel core: everything that does not need Blender.

Never import ``bpy``, ``bmesh`` or ``mathutils`` anywhere below this package.
"""

__version__ = "0.1.0"
