"""Read / write a cloud or a lattice for ``towerskel georef --apply``.

A lattice is a ``.dxf`` file or a TowerSkel lattice text file (first line
``# towerskel-lattice``); anything else is read as a cloud with
:func:`towerskel.core.io.read_cloud`.  The output kind follows the input:
a cloud is written as binary PLY (double, global coordinates); a lattice as
DXF when the output name ends in ``.dxf``, else in the lattice text format.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..cloud import PointCloud
from ..errors import InputFileError
from ..lattice import Lattice

LATTICE_SIGNATURE = "# towerskel-lattice"


def is_lattice_file(path: str | os.PathLike) -> bool:
    p = Path(path)
    if p.suffix.lower() == ".dxf":
        return True
    if p.is_file() and p.suffix.lower() in (".txt", ".tsl", ".lattice"):
        try:
            with open(p, encoding="utf-8", errors="replace") as fh:
                return fh.readline().startswith(LATTICE_SIGNATURE)
        except OSError:
            return False
    return False


def read_cloud_or_lattice(path: str | os.PathLike) -> PointCloud | Lattice:
    p = Path(path)
    if not p.exists():
        raise InputFileError("file not found", p)
    if is_lattice_file(p):
        if p.suffix.lower() == ".dxf":
            from ..export.dxf import read_dxf
            return read_dxf(p)
        from ..export.text_format import read_lattice_text
        return read_lattice_text(p)
    from ..io import read_cloud
    return read_cloud(p)


def write_cloud_or_lattice(path: str | os.PathLike, obj: PointCloud | Lattice) -> Path:
    p = Path(path)
    if isinstance(obj, Lattice):
        if p.suffix.lower() not in (".dxf", ".txt"):
            raise InputFileError("a transformed lattice is written as .dxf or lattice text .txt: give an output name "
                                 "ending in one of them", p)
        if p.suffix.lower() == ".dxf":
            from ..export.dxf import write_dxf
            write_dxf(obj, p)
        else:
            from ..export.text_format import write_lattice_text
            write_lattice_text(obj, p)
        return p
    if p.suffix.lower() != ".ply":
        raise InputFileError("a transformed cloud is written as PLY: give an output name ending in .ply", p)
    from ..io import write_ply
    write_ply(p, obj)
    return p
