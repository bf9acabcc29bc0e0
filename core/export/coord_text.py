"""A lattice's real-world coordinates as text, made once for both of its files.

The DXF (:func:`~.dxf.write_dxf`) and the lattice text file (:func:`~.text_format.write_lattice_text`)
write every node and every path point of a lattice in real-world coordinates as ``repr`` of the float64
(the shortest text that reads back as the same number).  On a raw skeleton graph that is most of their
work (12,568 path points on the 6.2 M-point default tower: ``repr`` of 38 k floats in each file).  A job
writing both makes the texts once (:class:`CoordinateText`) and hands them to both writers; each writer
uses them only for the lattice they were made of, so the files are byte for byte what they are without.
"""

from __future__ import annotations

import numpy as np


def float_texts(a: np.ndarray) -> list[str]:
    """``repr`` of every float64 of ``a``, in C order (``repr(float(x))``, as the writers write them)."""
    return [repr(x) for x in np.asarray(a, dtype=np.float64).ravel().tolist()]


class CoordinateText:
    """The real-world coordinates of ``lattice``'s nodes (``nodes``: 3 texts per node, flat) and of each
    beam's path (:meth:`path`, made when first asked), as the writers write them."""

    def __init__(self, lattice):
        self.lattice = lattice
        self._offset = np.asarray(lattice.offset, dtype=np.float64)
        self.nodes = float_texts(lattice.nodes + self._offset)
        self._paths: dict[int, list[str]] = {}

    def path(self, k: int) -> list[str]:
        """3 texts per point of beam ``k``'s path (x, y, z, x, y, z, ...)."""
        t = self._paths.get(k)
        if t is None:
            t = self._paths[k] = float_texts(self.lattice.edge_paths[k] + self._offset)
        return t

    @staticmethod
    def of(lattice, coords) -> "CoordinateText | None":
        """``coords`` when made of this very lattice, else None (the writer then formats as before)."""
        return coords if coords is not None and coords.lattice is lattice else None
