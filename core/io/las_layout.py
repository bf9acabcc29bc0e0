"""The byte layout of a LAS / LAZ file, checked against the file's size before laspy or lazrs reads it.

laspy loops over the header's record counts and lazrs allocates what the chunk table says, before
either looks at the size of the file: a header declaring 4 G variable-length records kept laspy busy
for minutes, and a chunk table of 0xFF bytes made lazrs ask for 64 GB and abort the process (a Rust
allocation failure is not an exception).  :func:`check_layout` reads the fixed header with ``struct``
and walks the records it declares, never further than the file's bytes reach:

* the signature, the header size and the offset to the points;
* the variable-length records (VLRs): each must fit between the header and the points;
* LAS 1.4's extended records (EVLRs): each must fit between the points and the end of the file;
* for LAZ, the ``laszip encoded`` VLR, the chunk table's offset, version and chunk count against the
  declared point count and the bytes of the point data; then the table itself (lazrs, now bounded):
  its chunk sizes must add up to the bytes between the points' start and the table, and (variable
  chunks) its point counts to the declared count.

A file cut short (its chunk table, VLRs or points beyond its end) is called truncated; a layout that
could not be written by any writer (records that overlap, counts no file of this size can hold) is
called an impossible header or a corrupt chunk table.  Each refusal is one line naming the file.
"""

from __future__ import annotations

import io
import os
import struct
from dataclasses import dataclass

from .common import fail

SIGNATURE = b"LASF"
VLR_HEADER = 54
EVLR_HEADER = 60
LASZIP_USER = b"laszip encoded"
LASZIP_RECORD = 22204
#: the LAS header's fields up to the point count of LAS 1.0-1.2 (the smallest valid header)
MIN_HEADER = 227


@dataclass
class LasLayout:
    """What the layout check learnt: the declared points, where they start, and whether a LAZ file's chunk
    table was found whole (then a decoding error means damaged bytes, not a file cut short)."""

    points: int
    point_start: int
    compressed: bool
    record_length: int = 0
    chunks_checked: bool = False


def check_layout(path) -> LasLayout:
    """Refuse a LAS/LAZ whose declared records cannot lie in its bytes (see the module doc)."""
    p = os.fspath(path)
    size = os.path.getsize(p)
    with open(p, "rb") as f:
        head = f.read(375)
        if not head.startswith(SIGNATURE):
            raise fail(p, "not a valid LAS/LAZ file: it does not start with 'LASF'")
        if len(head) < MIN_HEADER:
            raise fail(p, f"truncated LAS: the file ends inside its header ({size} bytes)")
        minor = head[25]
        (header_size, start, n_vlr) = struct.unpack_from("<HII", head, 94)
        fmt = head[104]
        n_points = struct.unpack_from("<I", head, 107)[0]
        if minor >= 4 and len(head) >= 255:
            n_points = struct.unpack_from("<Q", head, 247)[0]
        if header_size < MIN_HEADER:
            raise fail(p, f"impossible LAS header: its size is {header_size} bytes (at least {MIN_HEADER})")
        if start < header_size:
            raise fail(p, f"impossible LAS header: the points start at byte {start:,}, inside the "
                          f"{header_size}-byte header")
        laszip, records_end = _walk_vlrs(p, f, size, header_size, start, n_vlr)
        if start > size:
            if start == records_end:
                raise fail(p, f"truncated LAS: the file ends at byte {size:,}, before its points start "
                              f"(at byte {start:,}, right after the header and its records)")
            raise fail(p, f"impossible LAS header: the points start at byte {start:,}, beyond the end of the file "
                          f"({size:,} bytes; the header and its records end at byte {records_end:,})")
        if minor >= 4 and len(head) >= 247:
            first_evlr, n_evlr = struct.unpack_from("<QI", head, 235)
            _walk_evlrs(p, f, size, start, first_evlr, n_evlr)
        layout = LasLayout(points=int(n_points), point_start=int(start), compressed=bool(fmt & 0x80),
                           record_length=int(struct.unpack_from("<H", head, 105)[0]))
        if layout.compressed:
            if laszip is None:
                raise fail(p, "corrupt LAZ: its points are marked compressed but it has no 'laszip encoded' record")
            layout.chunks_checked = _check_chunk_table(p, f, size, layout, laszip)
    return layout


def _walk_vlrs(p, f, size: int, header_size: int, start: int, n_vlr: int) -> tuple[bytes | None, int]:
    """Walk the VLR headers between the header and the points: (the laszip record's data or None, the byte
    where the records end)."""
    pos, laszip = header_size, None
    end = min(start, size)
    for i in range(n_vlr):  # every step advances 54 bytes or more, so at most (start - header) / 54 steps
        if pos + VLR_HEADER > end:
            if pos + VLR_HEADER > size and start > size:
                raise fail(p, f"truncated LAS: the file ends inside its variable-length records (record {i + 1} "
                              f"of {n_vlr:,})")
            raise fail(p, f"impossible LAS header: it declares {n_vlr:,} variable-length records, but only {i} "
                          f"fit between the header and the points (at byte {start:,})")
        f.seek(pos)
        rec = f.read(VLR_HEADER)
        user, record_id, length = rec[2:18].rstrip(b"\0"), *struct.unpack_from("<HH", rec, 18)
        if user == LASZIP_USER and record_id == LASZIP_RECORD:
            laszip = f.read(length)
        pos += VLR_HEADER + length
    if pos > start and n_vlr:
        if pos > size and start > size:
            raise fail(p, "truncated LAS: the file ends inside its variable-length records")
        raise fail(p, f"impossible LAS header: its variable-length records end at byte {pos:,}, after the point "
                      f"data's start (byte {start:,})")
    return laszip, pos


def _walk_evlrs(p, f, size: int, start: int, first: int, n: int) -> None:
    """LAS 1.4's extended VLRs must lie between the points and the end of the file."""
    if n == 0:
        return
    if first < start:
        raise fail(p, f"impossible LAS header: its extended records start at byte {first:,}, before the points "
                      f"(byte {start:,})")
    pos = first
    for i in range(n):  # every step advances 60 bytes or more: at most size / 60 steps
        if pos + EVLR_HEADER > size:
            what = "truncated LAS: the file ends" if i else "truncated or impossible LAS header: the file ends"
            raise fail(p, f"{what} before extended record {i + 1} of {n:,} (at byte {pos:,} of {size:,})")
        f.seek(pos + 20)
        (length,) = struct.unpack("<Q", f.read(8))
        pos += EVLR_HEADER + length
    if pos > size:
        raise fail(p, f"truncated LAS: its extended records end at byte {pos:,}, beyond the end of the file "
                      f"({size:,} bytes)")


def _check_chunk_table(p, f, size: int, layout: LasLayout, laszip: bytes) -> bool:
    """The LAZ chunk table against the header and the file (True: checked whole; False: a pointwise
    compressed file without a chunk table, which laspy reads on its own)."""
    if len(laszip) < 34:
        raise fail(p, "corrupt LAZ: its 'laszip encoded' record is too short")
    compressor = struct.unpack_from("<H", laszip, 0)[0]
    chunk_size = struct.unpack_from("<I", laszip, 12)[0]
    if compressor not in (2, 3):
        return False
    n, start = layout.points, layout.point_start
    if start + 8 > size:
        raise fail(p, f"truncated LAZ: the file ends at byte {size:,}, where its compressed points start")
    f.seek(start)
    (table,) = struct.unpack("<q", f.read(8))
    where = "its chunk table"
    if table == -1:  # written by a streaming writer: the offset is in the file's last 8 bytes
        f.seek(size - 8)
        (table,) = struct.unpack("<q", f.read(8))
        where = "its chunk table (by the offset in its last 8 bytes)"
    data_bytes = table - start - 8
    if table > size - 8:
        most = start + 8 + 2 * n * layout.record_length + (1 << 16)  # compressed points are never twice as large
        if table > most:
            raise fail(p, f"corrupt LAZ: {where} would be at byte {table:,}, beyond what {n:,} compressed points "
                          f"could fill (the file has {size:,} bytes)")
        raise fail(p, f"truncated LAZ: {where} should be at byte {table:,} but the file ends at byte "
                      f"{size:,} (cut short; a writer puts the table last)")
    if data_bytes < 0:
        raise fail(p, f"corrupt LAZ: its chunk table offset ({table:,}) points before the compressed points")
    f.seek(table)
    version, count = struct.unpack("<II", f.read(8))
    if version != 0:
        raise fail(p, f"corrupt LAZ chunk table: version {version} (only 0 exists)")
    variable = chunk_size == 0xFFFFFFFF
    if variable:
        most = max(min(n, data_bytes), 1)
        if count > most:
            raise fail(p, f"corrupt LAZ chunk table: it lists {count:,} chunks, more than the {most:,} that "
                          f"{n:,} points in {data_bytes:,} bytes can make")
    else:
        want = -(-n // max(chunk_size, 1))
        if count not in (want, want + 1) and not (n == 0 and count <= 1):
            raise fail(p, f"the LAZ header declares {n:,} points, {_chunks(want)} of {chunk_size:,}, but its "
                          f"chunk table lists {count:,}: the header's point count or the chunk table is damaged")
    if count == 0:
        return True
    entries = _read_table(p, f, table, laszip)
    sizes = sum(int(b) for _, b in entries)
    if len(entries) != count or sizes != data_bytes:
        raise fail(p, f"corrupt LAZ chunk table: the sizes of its {_chunks(count)} add up to {sizes:,} bytes, the compressed "
                      f"points take {data_bytes:,}")
    if variable:
        points = sum(int(a) for a, _ in entries)
        if points != n:
            raise fail(p, f"the LAZ header declares {n:,} points but its chunk table holds {points:,}: the "
                          "header's point count or the chunk table is damaged")
    return True


def _chunks(k: int) -> str:
    return f"{k:,} chunk{'s' if k != 1 else ''}"


def _read_table(p, f, table: int, laszip: bytes) -> list:
    """The (points, bytes) of each chunk, decoded by lazrs (its count checked first, so bounded)."""
    import lazrs

    from .las import _one_line, is_lazrs_panic

    f.seek(table)
    src = io.BytesIO(f.read())
    try:
        return list(lazrs.read_chunk_table_only(src, lazrs.LazVlr(laszip)))
    except BaseException as exc:  # lazrs's errors, and its Rust panics (pyo3_runtime.PanicException)
        if not (isinstance(exc, Exception) or is_lazrs_panic(exc)):
            raise
        raise fail(p, f"corrupt LAZ chunk table: {_one_line(exc)}") from None
