"""Minimal PNG reading and writing for the harness (no image library in the
harness's dependencies): 8- and 16-bit grey, grey-alpha, RGB and RGBA,
non-interlaced; and sRGB decoding of what `fragtex render` writes."""

import struct
import zlib

_CHANNELS = {0: 1, 4: 2, 2: 3, 6: 4}
_TYPES = {1: 0, 2: 4, 3: 2, 4: 6}


def write_png(path, width, height, rows, channels=3, bits=8):
    """rows: `height` lists of `width * channels` integer samples."""
    fmt = "B" if bits == 8 else ">H"
    raw = bytearray()
    for r in rows:
        assert len(r) == width * channels, (len(r), width, channels)
        raw.append(0)
        for v in r:
            raw += struct.pack(fmt, int(v))

    def chunk(tag, data):
        body = tag + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    head = struct.pack(">IIBBBBB", width, height, bits, _TYPES[channels], 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", head) + chunk(b"IDAT", zlib.compress(bytes(raw))) + chunk(b"IEND", b""))


def read_png(path):
    """(width, height, channels, bits, rows of integer samples)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat = 8, b""
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        tag = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + n]
        if tag == b"IHDR":
            w, h, bits, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert interlace == 0
        elif tag == b"IDAT":
            idat += body
        pos += 12 + n
    ch = _CHANNELS[ctype]
    bpp = ch * bits // 8
    stride = w * bpp
    raw = zlib.decompress(idat)
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 255
        prev = line
        if bits == 8:
            rows.append(list(line))
        else:
            rows.append(list(struct.unpack(">%dH" % (w * ch), bytes(line))))
    return w, h, ch, bits, rows


def srgb_to_linear(c):
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def read_linear(path):
    """A `fragtex render` PNG as linear RGB: rows of (r, g, b) tuples."""
    w, h, ch, bits, rows = read_png(path)
    top = float((1 << bits) - 1)
    out = []
    for r in rows:
        out.append([tuple(srgb_to_linear(r[x * ch + k] / top) for k in range(3)) for x in range(w)])
    return out
