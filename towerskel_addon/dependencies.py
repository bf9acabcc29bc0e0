"""The libraries the add-on needs beyond Blender, and a one-line message naming what is wrong with one.

Blender ships numpy but not scipy, scikit-image, networkx, ezdxf or laspy:
the extension archive carries them as wheels, and each archive is built for
one range of Blender versions, because each range ships its own Python and
numpy (``scripts/build_extension.py``).  A library that is missing, or a
release that asks for another numpy than the one Blender runs, is reported
as what it is — the library, its version, the numpy it needs, the numpy and
Blender found, and the archive this copy was built for — before any work
starts, never as "not available" or as a traceback from deep inside the run.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import re
import tomllib
from pathlib import Path

from ..core.errors import TowerSkelError

#: import name -> (distribution, what it is needed for)
LIBRARIES = {
    "scipy": ("scipy", "the pipeline, Choose Parameters and the clean lattice"),
    "skimage": ("scikit-image", "the pipeline's skeleton"),
    "networkx": ("networkx", "the lattice graph"),
    "ezdxf": ("ezdxf", "DXF export"),
    "laspy": ("laspy", "reading LAS/LAZ files"),
    "lazrs": ("lazrs", "reading LAZ files"),
    "shapely": ("shapely", "IFC export (IfcOpenShell's geometry)"),
    "ifcopenshell": ("ifcopenshell", "IFC export"),
}
PIPELINE = ("scipy", "skimage", "networkx")
EXPORT = ("ezdxf",)
IFC = ("shapely", "ifcopenshell")

_MANIFEST = Path(__file__).resolve().parents[1] / "blender_manifest.toml"
_SPEC = re.compile(r"^\s*(==|!=|<=|>=|<|>|~=)\s*([0-9][0-9.]*)")


def _version(text: str) -> tuple[int, ...]:
    out = []
    for part in text.split("."):
        digits = re.match(r"\d+", part)
        if digits is None:
            break
        out.append(int(digits.group()))
    return tuple(out)


def _cmp(a: tuple, b: tuple) -> int:
    n = max(len(a), len(b))
    a, b = a + (0,) * (n - len(a)), b + (0,) * (n - len(b))
    return (a > b) - (a < b)


def satisfies(version: str, spec: str) -> bool:
    """``version`` meets the comma-separated specifier ``spec`` (">=1.26.4,<2.7"); ``~=`` taken as ``>=``."""
    have = _version(version)
    for clause in filter(None, (c.strip() for c in spec.split(","))):
        m = _SPEC.match(clause)
        if m is None:
            continue
        op, want = m.group(1), _version(m.group(2))
        c = _cmp(have, want)
        ok = {"==": c == 0, "!=": c != 0, "<=": c <= 0, ">=": c >= 0, "<": c < 0, ">": c > 0, "~=": c >= 0}[op]
        if not ok:
            return False
    return True


def numpy_requirement(dist: str) -> str:
    """What ``dist`` (installed) asks of numpy, e.g. ">=1.26.4,<2.7" ("" when nothing)."""
    try:
        reqs = importlib.metadata.requires(dist) or []
    except importlib.metadata.PackageNotFoundError:
        return ""
    for req in reqs:
        head, _, marker = req.partition(";")
        if "extra" in marker:
            continue
        m = re.match(r"^\s*numpy\s*(\(?[^()]*\)?)\s*$", head, re.I)
        if m:
            clauses = [c for c in m.group(1).strip("() ").replace(" ", "").split(",") if c]
            return ",".join(sorted(clauses, key=lambda c: not c.startswith(">")))  # the lower bound first
    return ""


def archive_range() -> str:
    """The Blender versions this copy's manifest claims, e.g. "Blender 4.4.0 to before 5.1.0"."""
    try:
        data = tomllib.loads(_MANIFEST.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "an unknown range of Blender versions"
    lo, hi = data.get("blender_version_min", "?"), data.get("blender_version_max")
    return f"Blender {lo} to before {hi}" if hi else f"Blender {lo} and later"


def _context() -> tuple[str, str]:
    import bpy
    import numpy

    return bpy.app.version_string, numpy.__version__


def describe(module: str, error: BaseException | None = None) -> str:
    """One line: what is wrong with ``module`` here (missing, wrong numpy, or its import error)."""
    dist, needed_for = LIBRARIES.get(module, (module, "TowerSkel"))
    blender, numpy_version = _context()
    fix = (f"install the TowerSkel archive built for Blender {blender} "
           f"(towerskel-<version>-blender<range>-<platform>.zip; this copy is for {archive_range()})")
    try:
        version = importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        version = None
    if version is None:
        return f"{dist}, needed for {needed_for}, is not installed in Blender {blender}: {fix}"
    need = numpy_requirement(dist)
    if need and not satisfies(numpy_version, need):
        return (f"{dist} {version} (needed for {needed_for}) needs numpy {need}, but Blender {blender} ships "
                f"numpy {numpy_version}: {fix}")
    why = f"{type(error).__name__}: {error}" if error is not None else "it fails to import"
    return (f"{dist} {version} (needed for {needed_for}) does not load in Blender {blender} with numpy "
            f"{numpy_version} ({why}): {fix}")


def problem(modules=PIPELINE) -> str | None:
    """The first of ``modules`` that is missing, needs another numpy or fails to import, described; else None."""
    blender, numpy_version = _context()
    for module in modules:
        dist = LIBRARIES.get(module, (module, ""))[0]
        need = numpy_requirement(dist)
        if need and not satisfies(numpy_version, need):
            return describe(module)
        try:
            importlib.import_module(module)
        except Exception as ex:  # ImportError, or an AttributeError of a mismatched numpy
            return describe(module, ex)
    return None


def require(modules=PIPELINE) -> None:
    """Raise :class:`TowerSkelError` with :func:`problem`'s line when a library is not usable."""
    msg = problem(modules)
    if msg:
        raise TowerSkelError(msg)


def import_error_text(ex: ImportError) -> str | None:
    """The :func:`describe` line for an ImportError raised by a library of :data:`LIBRARIES` (else None)."""
    name = (getattr(ex, "name", None) or "").split(".")[0]
    for module in LIBRARIES:
        if name == module:
            return describe(module, ex)
    text = str(ex)
    if "numpy" in name or "numpy" in text:  # a library asking for a numpy feature this Blender lacks
        for module in PIPELINE + EXPORT:
            msg = problem((module,))
            if msg:
                return msg
    return None


_QUICK: dict = {}  # modules -> the quick check's answer (a panel asks at every redraw)


def quick_problem(modules) -> str | None:
    """What :func:`problem` would say, found without importing (for panels and menus, which draw often): a
    library not found, or one that asks for another numpy; also a real import of ``modules`` that failed
    before (:func:`note_failure`).  None: the libraries are there (their import is still checked on use)."""
    import importlib.util

    key = tuple(modules)
    if key in _QUICK:
        return _QUICK[key]
    _, numpy_version = _context()
    answer = None
    for module in key:
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        need = numpy_requirement(LIBRARIES.get(module, (module, ""))[0]) if found else ""
        if not found or (need and not satisfies(numpy_version, need)):
            answer = describe(module) if found else describe(module, ImportError(f"No module named '{module}'"))
            break
    _QUICK[key] = answer
    return answer


def note_failure(modules, message: str) -> None:
    """A real import of ``modules`` failed with ``message``: panels show it from now on."""
    _QUICK[tuple(modules)] = message
