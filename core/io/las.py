"""LAS / LAZ reader (laspy, LAZ through the lazrs backend).

Coordinates are the scaled values (``X * scale + offset``) in float64.
Classification, intensity and RGB (16-bit scaled to 8-bit) are kept; the
class filter itself is applied by :func:`..common.finish`.  The CRS is
reported as ``"EPSG:NNNN"`` when the WKT or GeoTIFF VLR names an EPSG code
(for a compound CRS, the horizontal one); otherwise ``None``.
"""

from __future__ import annotations

import os
import re

import numpy as np

from .common import RawCloud, colors_to_uint8, fail
from .las_layout import LasLayout, check_layout


def read_las(path: str | os.PathLike) -> RawCloud:
    p = os.fspath(path)
    try:
        import laspy
    except ImportError:  # a dependency of the project; say so plainly
        raise fail(p, "reading LAS/LAZ needs the 'laspy' package (pip install laspy lazrs)") from None
    header, layout = open_header(p)
    try:
        las = laspy.read(p)
    except BaseException as exc:
        if not is_lazrs_panic(exc) and not isinstance(exc, Exception):
            raise
        raise points_error(p, exc, header.point_count, layout) from None
    try:
        n_header = int(las.header.point_count)
        xyz = np.empty((len(las.points), 3), dtype=np.float64)
        xyz[:, 0], xyz[:, 1], xyz[:, 2] = las.x, las.y, las.z
        dims = set(las.point_format.dimension_names)
        colors = colors_to_uint8(las.red, las.green, las.blue) if {"red", "green", "blue"} <= dims else None
        intensity = np.asarray(las.intensity) if "intensity" in dims else None
        cls = np.asarray(las.classification).astype(np.uint8) if "classification" in dims else None
    except Exception as exc:
        raise fail(p, f"cannot decode LAS/LAZ points: {_one_line(exc)}") from None
    if len(xyz) < n_header:
        raise short_error(p, n_header, len(xyz))
    return RawCloud(xyz=xyz, colors=colors, intensity=intensity, classification=cls, crs=_crs(las.header),
                    unit=crs_unit(las.header))


def open_header(p: str):
    """(laspy's header, the :class:`~.las_layout.LasLayout`) of ``p``: the layout is checked first, so laspy
    and lazrs never loop over counts the file cannot hold nor allocate what a damaged chunk table says."""
    import laspy

    layout = check_layout(p)
    try:
        with laspy.open(p) as reader:
            header = reader.header
    except BaseException as exc:  # laspy raises many kinds (LaspyException, ValueError, struct.error, ...)
        if not is_lazrs_panic(exc) and not isinstance(exc, Exception):
            raise
        raise fail(p, f"not a valid LAS/LAZ file: {_one_line(exc)}") from None
    _check_size(p, header)
    _check_scales(p, header)
    return header, layout


def is_lazrs_panic(exc: BaseException) -> bool:
    """lazrs (Rust, through pyo3) reports a panic as ``pyo3_runtime.PanicException``, a BaseException that
    no ``except Exception`` catches; the module exists only once a panic happened, so it is known by name."""
    kind = type(exc)
    return kind.__name__ == "PanicException" and kind.__module__ == "pyo3_runtime"


def points_error(path, exc: BaseException, declared: int, layout: "LasLayout | None" = None):
    """The reader's words for laspy failing on the points: a LAZ cut short, or one whose layout is whole
    (its chunk table accounts for every byte) but whose compressed points do not decode."""
    text = _one_line(exc)
    whole = layout is not None and layout.chunks_checked
    if is_lazrs_panic(exc) or whole or "fill whole buffer" not in text and "unexpected end" not in text.lower():
        if whole or is_lazrs_panic(exc):
            return fail(path, f"corrupt LAZ: the compressed points do not decode ({text}); the file is complete "
                              "(its chunk table accounts for every byte), so bytes inside it are damaged")
        return fail(path, f"cannot read LAS/LAZ points: {text}")
    return fail(path, f"truncated LAZ: the compressed points end early (the header declares {declared} points)")


def short_error(path, declared: int, got: int):
    return fail(path, f"truncated LAS/LAZ: the header declares {declared} points but only {got} could be read")


#: The smallest LAS scale accepted (metres, or the CRS's unit, per integer step): below it the whole int32
#: range of a coordinate spans less than a millimetre, so every point of the axis would be one point.
MIN_SCALE = 1e-3 / 2.0 ** 32


def _check_scales(path, header) -> None:
    """A zero, negative, non-finite or vanishing scale would collapse or scramble every coordinate of its axis."""
    scales = np.asarray(header.scales, dtype=np.float64)
    offsets = np.asarray(header.offsets, dtype=np.float64)
    for axis, sc, off in zip("xyz", scales, offsets):
        if not (np.isfinite(sc) and sc > 0):
            raise fail(path, f"impossible LAS header: the {axis} scale is {sc:g} (it must be a positive number; "
                             f"with it every {axis} would be {off:g})")
        if sc < MIN_SCALE:
            raise fail(path, f"impossible LAS header: the {axis} scale is {sc:g}, so every {axis} of the file lies "
                             f"within {sc * 2.0 ** 32:.2g} of the offset {off:g} (a damaged header; usual scales are "
                             "0.01 to 0.0001)")
        if not np.isfinite(off):
            raise fail(path, f"impossible LAS header: the {axis} offset is {off:g}")


def _check_size(path, header) -> None:
    """For uncompressed LAS, compare the file size with what the header declares."""
    if header.are_points_compressed:
        return
    n = int(header.point_count)
    rec = int(header.point_format.size)
    start = int(header.offset_to_point_data)
    size = os.path.getsize(path)
    # records that may follow the points: LAS 1.4 EVLRs, LAS 1.3 internal waveform packets
    after = [int(getattr(header, a, 0) or 0) for a in ("start_of_first_evlr", "start_of_waveform_data_packet_record")]
    after = [a for a in after if start < a <= size]
    end = min(after) if after else size
    have = max(0, end - start) // rec if rec else 0
    if have < n:
        raise fail(path, f"truncated LAS: the header declares {n} points but the file holds only {have} "
                         "(cut short, or the header overstates the count)")
    if have > n and not after:
        raise fail(path, f"the LAS header declares {n} points but the file holds {have}: "
                         "the header understates the point count")


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text[:200]


def _crs_records(header) -> tuple[list[str], list[dict]]:
    """The header's CRS descriptions: the WKT strings and the GeoTIFF key sets (key id -> value), VLRs
    then EVLRs."""
    records = list(header.vlrs) + list(getattr(header, "evlrs", None) or [])
    wkts, keysets = [], []
    for v in records:
        wkt = getattr(v, "string", None)
        if isinstance(wkt, bytes):
            wkt = wkt.decode("ascii", "replace")
        if isinstance(wkt, str) and wkt.strip():
            wkts.append(wkt)
        keys = getattr(v, "geo_keys", None)
        if keys:
            keysets.append({int(k.id): int(k.value_offset) for k in keys})
    return wkts, keysets


def _crs(header) -> str | None:
    """Best effort "EPSG:NNNN" from the header's VLRs/EVLRs; None when unknown."""
    try:
        wkts, keysets = _crs_records(header)
        for wkt in wkts:
            code = epsg_from_wkt(wkt)
            if code:
                return f"EPSG:{code}"
        for found in keysets:
            for key in (3072, 2048):  # ProjectedCSTypeGeoKey, GeographicTypeGeoKey
                code = found.get(key)
                if code and 1024 <= code <= 32766:  # EPSG range per GeoTIFF 1.1
                    return f"EPSG:{code}"
    except Exception:  # the CRS is a courtesy: never fail a read for it
        return None
    return None


def crs_unit(header) -> str | None:
    """The linear unit of the header's projected CRS (``towerskel.core.units`` key; None: metres or unknown)."""
    from ..units import unit_from_geokeys, unit_from_wkt

    try:
        wkts, keysets = _crs_records(header)
        if wkts:
            return unit_from_wkt(wkts[0])
        if keysets:
            return unit_from_geokeys(keysets[0])
    except Exception:  # like the CRS itself: never fail a read for it
        return None
    return None


_AUTH = re.compile(r'\s*(?:AUTHORITY|ID)\s*\[\s*"EPSG"\s*,\s*"?(\d+)"?', re.I)


def epsg_from_wkt(wkt: str) -> int | None:
    """EPSG code of the horizontal CRS in a WKT1/WKT2 string, or None.

    For COMPD_CS / COMPOUNDCRS the projected (else geographic) component is
    taken, so AHN's "RD New + NAP height" gives 28992.
    """
    for kw in ("PROJCS", "PROJCRS", "PROJECTEDCRS", "GEOGCS", "GEOGCRS", "GEOGRAPHICCRS"):
        m = re.search(rf"\b{kw}\s*\[", wkt, re.I)
        if not m:
            continue
        start = m.end()
        depth, i = 1, start
        last = None
        while i < len(wkt) and depth:
            ch = wkt[i]
            if ch == "[":
                depth += 1
            elif ch == "]":
                depth -= 1
            elif ch == "," and depth == 1:
                a = _AUTH.match(wkt, i + 1)
                if a:
                    last = int(a.group(1))
            i += 1
        if last:
            return last
    return None
