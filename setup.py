"""Install the repository root as the package ``towerskel``.

The root folder is the Blender extension (``blender_manifest.toml`` and
``__init__.py`` live here), and ``core`` / ``towerskel_addon`` are its
sub-packages, so outside Blender the same code is imported as
``towerskel.core``.  Metadata lives in pyproject.toml.
"""
from setuptools import find_packages, setup

SUBPACKAGES = find_packages(include=["core", "core.*", "towerskel_addon", "towerskel_addon.*"])

setup(
    packages=["towerskel"] + [f"towerskel.{name}" for name in SUBPACKAGES],
    package_dir={"towerskel": "."},
)
