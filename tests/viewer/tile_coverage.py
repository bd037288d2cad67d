"""Checks that served tiles cover their whole rectangle, decoding the quantized-mesh-1.0 bytes here
(independently of the C++ codec): CesiumJS shows a hole wherever an available tile leaves part of
its rectangle empty. Checked: every tile of the deepest build level and of the refined levels whose
rectangle lies inside the data bounds (where the data ends inside a tile, part of it is rightly
empty).   usage: tile_coverage.py BASE_URL TERRAIN_ID
"""
import gzip
import json
import struct
import sys
import urllib.request


def get(url):
    return urllib.request.urlopen(url, timeout=30).read()


def zigzag(v):
    return (v >> 1) ^ -(v & 1)


def covered_fraction(data):
    """Sum of the triangles' areas in (u, v), over the tile's square."""
    if data[:2] == b"\x1f\x8b":
        data = gzip.decompress(data)
    (n,) = struct.unpack_from("<I", data, 88)  # vertex count after the 88-byte header
    offset, uvh = 92, []
    for _ in range(3):  # u, v, height: zig-zag deltas
        acc, out = 0, []
        for v in struct.unpack_from("<%dH" % n, data, offset):
            acc += zigzag(v)
            out.append(acc)
        uvh.append(out)
        offset += 2 * n
    wide = n > 65536
    offset += (-offset) % (4 if wide else 2)
    (t,) = struct.unpack_from("<I", data, offset)
    codes = struct.unpack_from("<%d%s" % (3 * t, "I" if wide else "H"), data, offset + 4)
    highest, idx = 0, []
    for c in codes:  # high-water-mark encoding
        idx.append(highest - c)
        highest += c == 0
    u, v = uvh[0], uvh[1]
    area = sum(abs((u[b] - u[a]) * (v[c] - v[a]) - (u[c] - u[a]) * (v[b] - v[a])) / 2
               for a, b, c in zip(idx[0::3], idx[1::3], idx[2::3]))
    return area / 32767 ** 2


def main(base, tid):
    layer = json.loads(get(f"{base}/v1/terrains/{tid}/layer.json"))
    record = json.loads(get(f"{base}/v1/terrains/{tid}"))
    w, s, e, n = layer["bounds"]
    built = record["levels"]["max_zoom"]
    bad, checked = [], 0
    for z in range(built, layer["maxzoom"] + 1):
        size = 180.0 / 2 ** z  # geographic TMS: 2^(z+1) x 2^z tiles, y from the south
        for r in layer["available"][z]:
            for x in range(r["startX"], r["endX"] + 1):
                for y in range(r["startY"], r["endY"] + 1):
                    tw, ts = x * size - 180, y * size - 90
                    if tw < w or ts < s or tw + size > e or ts + size > n:
                        continue
                    checked += 1
                    f = covered_fraction(get(f"{base}/v1/terrains/{tid}/{z}/{x}/{y}.terrain?v={layer['version']}"))
                    if f < 0.999:
                        bad.append(f"{z}/{x}/{y} {100 * f:.1f} %")
    print(f"{'ok' if checked and not bad else 'FAIL'}: {checked} tiles of levels {built}-{layer['maxzoom']} "
          f"inside the data, {len(bad)} not covering their rectangle {' '.join(bad[:8])}")
    return 0 if checked and not bad else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
