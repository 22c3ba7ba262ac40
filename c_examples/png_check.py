"""Checks PNG files a driver wrote: they exist, have the expected height and a plausible width
(panels of the given size side by side plus the colour bar), and are not blank (the decoded
pixels take many distinct values). Only the standard library: zlib and the PNG chunk layout.

Usage: python3 png_check.py PANEL_PX PANELS FILE [FILE ...]
"""
import struct
import sys
import zlib


def check(path, panel_px, panels):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    pos, idat, width, height = 8, b"", None, None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and colour in (2, 6), f"{path}: unexpected pixel format"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    assert height == panel_px + 60, f"{path}: height {height}, expected {panel_px + 60}"
    low = 16 + panels * (panel_px + 16) + 60
    assert low <= width <= low + 400, f"{path}: width {width} outside [{low}, {low + 400}]"
    bpp = 3 if colour == 2 else 4
    rows = unfilter(zlib.decompress(idat), width, height, bpp)
    colours = {bytes(r[k:k + 3]) for r in rows for k in range(0, len(r), bpp)}
    assert len(colours) > 20, f"{path}: only {len(colours)} distinct colours: blank?"
    print(f"{path}: {width} x {height}, {len(colours)} distinct colours")


def unfilter(raw, width, height, bpp):
    """Undoes the PNG row filters (None, Sub, Up, Average, Paeth)."""
    stride = width * bpp
    rows, previous = [], bytearray(stride)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = previous[i]
            c = previous[i - bpp] if i >= bpp else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        rows.append(line)
        previous = line
    return rows


if __name__ == "__main__":
    panel_px, panels = int(sys.argv[1]), int(sys.argv[2])
    for f in sys.argv[3:]:
        check(f, panel_px, panels)
