#!/usr/bin/env python3
"""Build the TowerSkel Blender extension archives with Blender's own builder: one per Blender range and platform.

    .venv/bin/python scripts/build_extension.py                          # every range, every platform
    .venv/bin/python scripts/build_extension.py --platform linux-x64     # one platform
    .venv/bin/python scripts/build_extension.py --range 4.2-4.3          # one range of Blender versions

Why one archive per range
-------------------------
The add-on needs scipy, scikit-image and friends, which Blender does not
ship, but they must work with the numpy and the Python that Blender does
ship, and those change between Blender versions (4.2 and 4.3: Python 3.11 with
numpy 1.24.3; 4.4 to 5.0: Python 3.11 with numpy 1.26.4; 5.1 on: Python 3.13
with numpy 2).  :data:`WHEEL_SETS` names each range, its numpy and the
releases pinned for it; each archive's manifest carries that range as
``blender_version_min`` / ``blender_version_max``, so Blender installs only
the archive meant for it (an extension platform holds one file per range and
platform of the same version).

What it does
------------
1. Downloads, into a wheel cache (default ``build/wheel-cache/<platform>-<cpXY>/``),
   the wheels of each range's pins for each requested platform, with
   ``pip download --only-binary=:all: --no-deps --python-version X.Y --platform ...``.
   A platform for which any dependency has no wheel is left out of that
   range with a warning.  Files already in the cache are not fetched again.
2. Stages each range under ``build/extension/stage-<range>/``: exactly the
   files and folders named in :data:`SHIPPED` (the root ``__init__.py``,
   ``core/``, ``towerskel_addon/``, ``LICENSE``; no ``__pycache__`` or
   ``*.pyc``), the wheels under ``wheels/``, and a copy of
   ``blender_manifest.toml`` with the range's Blender versions, the platforms
   built and the ``wheels`` list.  What is not listed (tests, scripts, README,
   setup.py...) never reaches the archive, so the manifest needs no exclusion
   list.  The repository's own manifest lists no wheels.
3. Runs the builder that ``blender --command extension build
   --split-platforms`` runs (``bl_pkg`` from the ``bpy`` module, or a real
   ``blender`` binary with ``--blender``), then Blender's validator on every
   archive written: ``build/extension/towerskel-<version>-blender<range>-<platform>.zip``
   (``--output-dir``), and ``build-info.json`` saying what was built.

Not bundled: numpy (Blender ships its own; bundling another breaks Blender),
pycolmap (tens of MB of native libraries per platform; COLMAP projects are
read without it only where the core reader supports that, else the import
reports that pycolmap is needed — see the README).

The version is the package's ``__version__`` in ``core/__init__.py``; the
manifest (literal TOML, read by Blender) must carry the same ``version``, and
the build stops with a one-line error when it does not.

Exit status 0 when every archive was built and validated.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parent.parent
MANIFEST = ROOT / "blender_manifest.toml"
VERSION_FILE = ROOT / "core" / "__init__.py"
DEFAULT_CACHE = ROOT / "build" / "wheel-cache"
DEFAULT_OUT = ROOT / "build" / "extension"

#: What the archive ships, relative to the repository root (besides the wheels and the
#: rewritten manifest): the extension's package and its licence, nothing for development.
SHIPPED = ("__init__.py", "blender_manifest.toml", "LICENSE", "core", "towerskel_addon")

class WheelSet(NamedTuple):
    """The wheels of one archive family: one range of Blender versions with one Python and one numpy.

    ``blender_min`` / ``blender_max`` go into the archive's manifest as
    ``blender_version_min`` / ``blender_version_max`` (Blender's maximum is
    exclusive: the first version *not* supported).  ``numpy`` is the numpy
    those Blender versions bundle: it is never shipped, but every pinned
    release must accept it (the version tests run each range with it).
    """

    name: str
    blender_min: str
    blender_max: str
    python: str
    numpy: str
    pins: dict

    @property
    def cp(self) -> str:
        return "cp" + self.python.replace(".", "")

    def archive_stem(self, version: str) -> str:
        return f"towerskel-{version}-blender{self.name}"


#: Distributions bundled as wheels whatever the Blender version: the closure
#: of the core's imports minus what Blender ships (numpy and the standard
#: library): scikit-image's run-time requirements, ezdxf and its
#: requirements, laspy with the lazrs LAZ backend, networkx.
COMMON = {
    "networkx": "3.6.1",
    "pillow": "13.0.0",
    "imageio": "2.38.2",
    "tifffile": "2026.3.3",
    "lazy_loader": "0.6",
    "packaging": "26.4",
    "ezdxf": "1.4.5",
    "pyparsing": "3.3.3",
    "typing_extensions": "4.16.0",
    "fonttools": "4.69.1",
    "laspy": "2.7.0",
    "lazrs": "0.8.2",
    # IFC export (File > Export > Lattice IFC): IfcOpenShell and the rest of its requirements
    # (numpy is Blender's; pyparsing and typing_extensions are above; shapely's release is per range)
    "ifcopenshell": "0.9.0.post1",
    "lark": "1.3.1",
    "isodate": "0.7.2",
    "python-dateutil": "4.0.0",
    "tzdata": "2026.6",
}

#: One archive per entry, per platform.  Blender 4.2 and 4.3 bundle numpy
#: 1.24.3, which scipy >= 1.16 and scikit-image 0.26 refuse (scikit-image 0.26
#: imports numpy.exceptions, new in numpy 1.25): they get scipy 1.15.3 and
#: scikit-image 0.25.2, the newest releases that accept it.  4.4 to 5.0 bundle
#: numpy 1.26.4 with Python 3.11; 5.1 to 5.3 Python 3.13 with numpy 2.2 (the
#: bpy module of each asks for numpy >= 2.2, < 3).  Each range is run in the
#: real ``bpy`` module of its versions with that numpy by
#: tests/blender/test_blender_versions.py; a Blender version no test has run
#: is outside every range.  shapely (IfcOpenShell's geometry) follows the same
#: rule: 2.2 asks for numpy >= 1.26, so 4.2 and 4.3 get 2.0.7 (numpy >= 1.14).
WHEEL_SETS = (
    WheelSet("4.2-4.3", "4.2.0", "4.4.0", "3.11", "1.24.3",
             {"scipy": "1.15.3", "scikit-image": "0.25.2", "shapely": "2.0.7", **COMMON}),
    WheelSet("4.4-5.0", "4.4.0", "5.1.0", "3.11", "1.26.4",
             {"scipy": "1.17.1", "scikit-image": "0.26.0", "shapely": "2.2.0", **COMMON}),
    WheelSet("5.1-5.3", "5.1.0", "5.4.0", "3.13", "2.2.6",
             {"scipy": "1.17.1", "scikit-image": "0.26.0", "shapely": "2.2.0", **COMMON}),
)
SETS_BY_NAME = {w.name: w for w in WHEEL_SETS}

#: Blender platform -> pip ``--platform`` tags (pip does not expand manylinux_2_x).
#: Blender 5.0 needs glibc 2.28 on Linux and macOS 11.2.  scipy 1.17.1 has arm64
#: wheels only for macOS 14+, so the macos-arm64 archive needs macOS 14 or newer.
#: IfcOpenShell's Linux wheels are manylinux_2_31 (glibc 2.31): on an older glibc
#: the archive still installs and runs, and only the IFC export says it cannot load.
PIP_PLATFORMS = {
    "linux-x64": ["manylinux_2_31_x86_64", "manylinux_2_28_x86_64", "manylinux_2_27_x86_64", "manylinux_2_26_x86_64",
                  "manylinux_2_24_x86_64", "manylinux_2_17_x86_64", "manylinux2014_x86_64",
                  "manylinux2010_x86_64", "manylinux1_x86_64"],
    "windows-x64": ["win_amd64"],
    "macos-arm64": ["macosx_14_0_arm64"],
    "macos-x64": ["macosx_11_0_x86_64"],
}
ALL_PLATFORMS = tuple(PIP_PLATFORMS)


def log(msg: str) -> None:
    print(f"[build_extension] {msg}", flush=True)


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "_", name).lower()


def _find_cached(folder: Path, dist: str, version: str) -> Path | None:
    want = f"{_norm(dist)}-{version}-"
    for p in sorted(folder.glob("*.whl")):
        if _norm(p.name.split("-")[0]) + "-" + p.name.split("-")[1] + "-" == want:
            return p
    return None


def download_wheels(platform: str, wset: WheelSet, cache: Path, pip_python: str) -> dict[str, Path] | None:
    """Wheel path per distribution of ``wset`` for ``platform``, or None when one has no wheel."""
    folder = cache / f"{platform}-{wset.cp}"
    folder.mkdir(parents=True, exist_ok=True)
    found: dict[str, Path] = {}
    missing = []
    for dist, version in wset.pins.items():
        hit = _find_cached(folder, dist, version)
        if hit is None:
            missing.append((dist, version))
        else:
            found[dist] = hit
    for dist, version in missing:
        cmd = [pip_python, "-m", "pip", "download", "--disable-pip-version-check", "-q",
               "--only-binary=:all:", "--no-deps", "--python-version", wset.python,
               "--implementation", "cp", "--abi", wset.cp, "--abi", "abi3", "--abi", "none",
               "-d", str(folder), f"{dist}=={version}"]
        for tag in PIP_PLATFORMS[platform]:
            cmd += ["--platform", tag]
        cmd += ["--platform", "any"]
        log(f"{platform} {wset.cp}: downloading {dist}=={version}")
        res = subprocess.run(cmd, capture_output=True, text=True)
        hit = _find_cached(folder, dist, version)
        if res.returncode != 0 or hit is None:
            tail = (res.stderr.strip().splitlines() or ["no wheel"])[-1]
            log(f"{platform}: no {wset.cp} wheel for {dist}=={version} ({tail}); "
                f"platform left out of Blender {wset.name}")
            return None
        found[dist] = hit
    return found


# ----------------------------------------------------------------- manifest
def _toml_list(values: list[str], indent: str = "  ") -> str:
    if not values:
        return "[\n]"
    return "[\n" + "".join(f'{indent}"{v}",\n' for v in values) + "]"


def _replace_list(text: str, key: str, values: list[str]) -> str:
    pat = re.compile(rf"^{key}\s*=\s*\[[^\]]*\]", re.M)
    if not pat.search(text):
        raise SystemExit(f"error: {MANIFEST}: no '{key} = [...]' entry to rewrite")
    return pat.sub(lambda m: f"{key} = {_toml_list(values)}", text, count=1)


def _replace_value(text: str, key: str, value: str) -> str:
    pat = re.compile(rf'^{key}\s*=\s*"[^"]*"', re.M)
    if not pat.search(text):
        raise SystemExit(f"error: {MANIFEST}: no '{key} = \"...\"' entry to rewrite")
    return pat.sub(lambda m: f'{key} = "{value}"', text, count=1)


def manifest_text(wset: WheelSet, platforms: list[str], wheels: list[str]) -> str:
    """The repository's manifest narrowed to one archive: its Blender range, platforms and wheels."""
    text = MANIFEST.read_text()
    text = _replace_value(text, "blender_version_min", wset.blender_min)
    text = _replace_value(text, "blender_version_max", wset.blender_max)
    text = _replace_list(text, "platforms", platforms)
    return text.rstrip("\n").replace("\n[permissions]", f"\nwheels = {_toml_list(wheels)}\n\n[permissions]", 1) + "\n"


# ------------------------------------------------------------------ version
_VERSION_LINE = re.compile(r"""^__version__\s*=\s*["']([^"']+)["']""", re.M)


def package_version(init_file: Path | None = None) -> str:
    """``__version__`` of ``core/__init__.py``, read as text (the package is not imported)."""
    init_file = init_file or VERSION_FILE
    found = _VERSION_LINE.search(init_file.read_text())
    if found is None:
        raise SystemExit(f"error: {init_file}: no __version__ = \"...\" line")
    return found.group(1)


def check_version(manifest: Path | None = None, init_file: Path | None = None) -> str:
    """The version, when the manifest's equals the package's; else a one-line error (SystemExit)."""
    manifest, init_file = manifest or MANIFEST, init_file or VERSION_FILE
    want = package_version(init_file)
    got = tomllib.loads(manifest.read_text()).get("version")
    if got != want:
        raise SystemExit(f"error: {manifest.name}: version {got!r} differs from __version__ {want!r} "
                         f"in {init_file.relative_to(init_file.parent.parent)}; make them equal")
    return want


# -------------------------------------------------------------------- stage
def stage_source(stage: Path) -> None:
    """Copy what ships (:data:`SHIPPED`, without ``__pycache__`` / ``*.pyc``) into ``stage``."""
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in SHIPPED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, stage / name, ignore=ignore)
        elif src.is_file():
            shutil.copy2(src, stage / name)
        else:
            raise SystemExit(f"error: {src}: missing; the archive needs it")


def run_builder(stage: Path, archive: Path, blender: str | None) -> int:
    """One archive per platform, ``<archive stem>-<platform>.zip`` (the builder adds the platform)."""
    args = ["build", "--source-dir", str(stage), "--output-filepath", str(archive), "--split-platforms"]
    return _extension_command(args, blender)


def validate(archive: Path, blender: str | None) -> int:
    return _extension_command(["validate", str(archive)], blender)


def _extension_command(args: list[str], blender: str | None) -> int:
    """``blender --command extension ARGS`` via a binary or the bpy module (in a subprocess)."""
    if blender:
        cmd = [blender, "--factory-startup", "--command", "extension", *args]
    else:
        code = ("import sys, bpy\n"
                "from bl_pkg import bl_extension_cli\n"
                "sys.exit(bl_extension_cli.cli_extension_handler(sys.argv[1:]))\n")
        cmd = [sys.executable, "-c", code, *args]
    return subprocess.run(cmd).returncode


# --------------------------------------------------------------------- main
def _link_or_copy(src: Path, dst: Path) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def build_set(wset: WheelSet, platforms: list[str], args, version: str, out_dir: Path) -> dict:
    """Stage, build and validate the archives of one Blender range; what it made, as a dict."""
    wheels_by_platform: dict[str, dict[str, Path]] = {}
    for plat in platforms:
        got = download_wheels(plat, wset, args.wheel_cache, args.pip_python)
        if got is not None:
            wheels_by_platform[plat] = got
    built_platforms = [p for p in platforms if p in wheels_by_platform]
    info = {"blender": wset.name, "blender_version_min": wset.blender_min,
            "blender_version_max": wset.blender_max, "python": wset.python, "numpy": wset.numpy,
            "platforms": built_platforms, "left_out": [p for p in platforms if p not in wheels_by_platform],
            "wheels": [], "archives": [], "ok": False}
    if not built_platforms:
        log(f"error: Blender {wset.name}: no platform has a complete set of wheels")
        return info
    # a universal2 wheel counts for both macOS platforms in Blender's builder: use it for both,
    # so no archive carries two wheels of one distribution
    if "macos-arm64" in wheels_by_platform and "macos-x64" in wheels_by_platform:
        for dist in wset.pins:
            for a, b in (("macos-arm64", "macos-x64"), ("macos-x64", "macos-arm64")):
                if wheels_by_platform[a][dist].name.endswith("_universal2.whl"):
                    wheels_by_platform[b][dist] = wheels_by_platform[a][dist]
    stage = out_dir / f"stage-{wset.name}"
    stage_source(stage)
    (stage / "wheels").mkdir()
    names: list[str] = []
    for plat in built_platforms:
        for path in wheels_by_platform[plat].values():
            if path.name not in names:
                names.append(path.name)
                _link_or_copy(path, stage / "wheels" / path.name)
    names.sort(key=str.lower)
    (stage / "blender_manifest.toml").write_text(
        manifest_text(wset, built_platforms, [f"./wheels/{n}" for n in names]))
    stem = wset.archive_stem(version)
    for old in out_dir.glob(f"{stem}-*.zip"):
        old.unlink()
    log(f"Blender {wset.name} (Python {wset.python}, numpy {wset.numpy}): building for "
        f"{', '.join(built_platforms)} ({len(names)} wheels)")
    if run_builder(stage, out_dir / f"{stem}.zip", args.blender) != 0:
        log(f"error: Blender's extension builder failed for Blender {wset.name}")
        return info
    archives = sorted(out_dir.glob(f"{stem}-*.zip"))
    if len(archives) != len(built_platforms):
        log(f"error: expected {len(built_platforms)} archives, found {[a.name for a in archives]}")
        return info
    failed = [a for a in archives if validate(a, args.blender) != 0]
    for a in archives:
        log(f"{a.relative_to(ROOT) if a.is_relative_to(ROOT) else a}  {a.stat().st_size / 1e6:.1f} MB")
    if info["left_out"]:
        log(f"Blender {wset.name}: left out (missing wheels): {', '.join(info['left_out'])}")
    if failed:
        log(f"error: validation failed for {[a.name for a in failed]}")
    info.update(wheels=names, archives=[a.name for a in archives], ok=not failed)
    return info


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--platform", action="append", choices=ALL_PLATFORMS,
                    help="build only for this platform (repeatable); default: all four")
    ap.add_argument("--range", action="append", choices=list(SETS_BY_NAME), dest="ranges",
                    help="build only the archives for this range of Blender versions (repeatable); "
                         "default: every range")
    ap.add_argument("--wheel-cache", type=Path, default=DEFAULT_CACHE,
                    help=f"wheel download cache (default {DEFAULT_CACHE.relative_to(ROOT)})")
    ap.add_argument("--output-dir", type=Path, default=DEFAULT_OUT,
                    help=f"where the .zip archives go (default {DEFAULT_OUT.relative_to(ROOT)})")
    ap.add_argument("--blender", help="use this blender binary instead of the bpy module's builder")
    ap.add_argument("--pip-python", default=sys.executable,
                    help="Python whose pip downloads the wheels (default: this one)")
    args = ap.parse_args(argv)
    try:
        version = check_version()
    except SystemExit as ex:
        log(str(ex))
        return 1

    platforms = list(dict.fromkeys(args.platform or ALL_PLATFORMS))
    sets = [SETS_BY_NAME[n] for n in dict.fromkeys(args.ranges or SETS_BY_NAME)]
    out_dir = args.output_dir.resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    made = [build_set(w, platforms, args, version, out_dir) for w in sets]
    (out_dir / "build-info.json").write_text(json.dumps({"version": version, "sets": made}, indent=1))
    return 0 if all(m["ok"] for m in made) else 1


if __name__ == "__main__":
    sys.exit(main())
