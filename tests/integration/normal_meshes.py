"""Test meshes for test_mesh_normals.py, written deterministically (no random
numbers, fixed formatting) in the formats tessera reads: OBJ, ascii PLY,
binary little-endian PLY, ascii and binary STL. Each mesh comes with a
camera that sees it obliquely (so that a surface lit by the headlight
differs from one drawn unlit) and has it fill a good part of the view.

The meshes, of different shapes, scales and units:
- sphere.ply: a bumpy closed sphere 10 cm across, binary PLY, no normals (a
  smooth closed surface, as a scan is); sphere.stl: a coarser one 3 m
  across as ascii STL (as scans are often exported: facet normals only);
- cad.stl and cad.obj: a part of boxes and cylinders 240 units across (a
  CAD export in millimetres) about 15 000 units from the origin, no normals:
  the binary STL has facet normals only, the OBJ shares the corners of each
  box and the rims of each cylinder between faces that meet at 90 degrees;
- terrain.ply: an open height field 100 m across, ascii PLY, no normals;
- torus.obj: a torus 80 cm across with its analytic vertex normals (vn);
- vase.ply: an open surface of revolution 1.2 m tall with vertex colours
  and no normals, binary PLY; vase.obj: the same as OBJ with colours on its
  vertex lines.

Run on its own, `python3 normal_meshes.py DIR` writes them into DIR and
prints each one's camera."""

import json
import math
import os
import struct
import sys


class Mesh:
    """Positions (x, y, z tuples), triangles (index triples, counter-clockwise
    seen from outside), and optional per-vertex normals and RGB colours."""

    def __init__(self):
        self.positions = []
        self.triangles = []
        self.normals = None
        self.colors = None

    def add(self, other):
        base = len(self.positions)
        self.positions += other.positions
        self.triangles += [(a + base, b + base, c + base) for a, b, c in other.triangles]

    def translated(self, offset):
        m = Mesh()
        m.positions = [(x + offset[0], y + offset[1], z + offset[2]) for x, y, z in self.positions]
        m.triangles = list(self.triangles)
        m.normals, m.colors = self.normals, self.colors
        return m

    def bounds(self):
        return ([min(p[a] for p in self.positions) for a in range(3)],
                [max(p[a] for p in self.positions) for a in range(3)])


# ---- Shapes -----------------------------------------------------------------

def icosphere(subdivisions):
    """A unit icosphere: 20 * 4^subdivisions triangles."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    verts = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
             (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    verts = [normalized(v) for v in verts]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
             (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
             (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        cache = {}

        def middle(a, b):
            key = (a, b) if a < b else (b, a)
            if key not in cache:
                pa, pb = verts[a], verts[b]
                verts.append(normalized(((pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2, (pa[2] + pb[2]) / 2)))
                cache[key] = len(verts) - 1
            return cache[key]

        refined = []
        for a, b, c in faces:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            refined += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = refined
    m = Mesh()
    m.positions, m.triangles = verts, faces
    return m


def normalized(v):
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return (v[0] / n, v[1] / n, v[2] / n)


def bumpy_sphere(radius, center, subdivisions=5):
    m = icosphere(subdivisions)
    out = Mesh()
    for x, y, z in m.positions:
        r = radius * (1.0 + 0.10 * math.sin(5 * x + 1.0) * math.sin(4 * y + 2.0) * math.sin(3 * z + 0.5)
                      + 0.04 * math.sin(9 * x + 7 * z))
        out.positions.append((center[0] + r * x, center[1] + r * y, center[2] + r * z))
    out.triangles = m.triangles
    return out


def box(lo, hi):
    """A closed box of 8 shared corners and 12 triangles, wound outward."""
    m = Mesh()
    m.positions = [(lo[0], lo[1], lo[2]), (hi[0], lo[1], lo[2]), (hi[0], hi[1], lo[2]), (lo[0], hi[1], lo[2]),
                   (lo[0], lo[1], hi[2]), (hi[0], lo[1], hi[2]), (hi[0], hi[1], hi[2]), (lo[0], hi[1], hi[2])]
    for a, b, c, d in ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 4, 7, 3)):
        m.triangles += [(a, b, c), (a, c, d)]
    return m


def cylinder(base, axis, radius, length, segments):
    """A closed cylinder from `base` along `axis` ('x' or 'z'): the rims are
    shared by the side and the caps, the caps are fans around a centre."""
    def point(u, v, w):  # u, v across the axis, w along it
        if axis == "z":
            return (base[0] + u, base[1] + v, base[2] + w)
        return (base[0] + w, base[1] + u, base[2] + v)

    m = Mesh()
    for ring in (0, 1):
        for i in range(segments):
            a = 2 * math.pi * i / segments
            m.positions.append(point(radius * math.cos(a), radius * math.sin(a), length * ring))
    m.positions += [point(0, 0, 0), point(0, 0, length)]
    bottom_center, top_center = 2 * segments, 2 * segments + 1
    for i in range(segments):
        j = (i + 1) % segments
        m.triangles += [(i, j, segments + j), (i, segments + j, segments + i)]
        m.triangles.append((bottom_center, j, i))
        m.triangles.append((top_center, segments + i, segments + j))
    return m  # along x, (u, v, w) -> (w, u, v) is a rotation: windings stay outward


def cad_part():
    """Millimetres: a plate with two bosses, a block and a pipe."""
    m = Mesh()
    m.add(box((0, 0, 0), (200, 120, 20)))
    m.add(cylinder((45, 35, 20), "z", 22, 55, 96))
    m.add(cylinder((45, 90, 20), "z", 15, 80, 80))
    m.add(box((110, 15, 20), (175, 70, 75)))
    m.add(cylinder((-20, 95, 45), "x", 12, 240, 64))
    return m.translated((14000.0, -6000.0, 2500.0))


def terrain(size_m, cells):
    m = Mesh()
    for j in range(cells + 1):
        for i in range(cells + 1):
            x, y = size_m * i / cells, size_m * j / cells
            z = (6.0 * math.sin(x / 13.0) * math.cos(y / 17.0) + 9.0 * math.exp(-((x - 60) ** 2 + (y - 40) ** 2) / 300.0)
                 + 1.5 * math.sin(x / 4.3 + y / 5.1))
            m.positions.append((x - size_m / 2, y - size_m / 2, z))
    for j in range(cells):
        for i in range(cells):
            a = j * (cells + 1) + i
            b, c, d = a + 1, a + cells + 2, a + cells + 1
            m.triangles += [(a, b, c), (a, c, d)]
    return m


def torus(major, minor, around, across):
    m = Mesh()
    m.normals = []
    for i in range(around):
        u = 2 * math.pi * i / around
        for j in range(across):
            v = 2 * math.pi * j / across
            n = (math.cos(v) * math.cos(u), math.cos(v) * math.sin(u), math.sin(v))
            m.positions.append(((major + minor * math.cos(v)) * math.cos(u),
                                (major + minor * math.cos(v)) * math.sin(u), minor * math.sin(v)))
            m.normals.append(n)
    for i in range(around):
        for j in range(across):
            a = i * across + j
            b = ((i + 1) % around) * across + j
            c = ((i + 1) % around) * across + (j + 1) % across
            d = i * across + (j + 1) % across
            m.triangles += [(a, b, c), (a, c, d)]
    return m


def vase(height_m, around, rings):
    m = Mesh()
    m.colors = []
    for k in range(rings + 1):
        z = height_m * k / rings
        r = 0.25 + 0.08 * math.sin(6.0 * z) + 0.05 * z
        for i in range(around):
            a = 2 * math.pi * i / around
            m.positions.append((r * math.cos(a) + 2.0, r * math.sin(a) - 1.0, z + 0.5))
            m.colors.append((int(127.5 + 127 * math.sin(4.0 * z)), int(127.5 + 127 * math.cos(a)),
                             int(127.5 + 127 * math.sin(2.0 * z + a))))
    for k in range(rings):
        for i in range(around):
            a = k * around + i
            b = k * around + (i + 1) % around
            m.triangles += [(a, b, b + around), (a, b + around, a + around)]
    # A bottom, so the vase is a cup: a fan around its centre.
    m.positions.append((2.0, -1.0, 0.5))
    m.colors.append((200, 200, 200))
    center = len(m.positions) - 1
    for i in range(around):
        m.triangles.append((center, (i + 1) % around, i))
    return m


# ---- Writers ----------------------------------------------------------------

def facet_normal(m, t):
    a, b, c = (m.positions[i] for i in t)
    u = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    v = (c[0] - a[0], c[1] - a[1], c[2] - a[2])
    n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    return normalized(n)


def write_obj(m, path):
    with open(path, "w") as f:
        f.write("# written by normal_meshes.py\n")
        for i, p in enumerate(m.positions):
            if m.colors:  # "v x y z r g b" with 0..1 channels, as MeshLab writes them
                f.write("v %.6f %.6f %.6f %.4f %.4f %.4f\n" % (p + tuple(c / 255.0 for c in m.colors[i][:3])))
            else:
                f.write("v %.6f %.6f %.6f\n" % p)
        if m.normals:
            for n in m.normals:
                f.write("vn %.6f %.6f %.6f\n" % n)
            for a, b, c in m.triangles:
                f.write("f %d//%d %d//%d %d//%d\n" % (a + 1, a + 1, b + 1, b + 1, c + 1, c + 1))
        else:
            for a, b, c in m.triangles:
                f.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))


def ply_header(m, form):
    lines = ["ply", "format %s 1.0" % form, "comment written by normal_meshes.py",
             "element vertex %d" % len(m.positions), "property float x", "property float y", "property float z"]
    if m.normals:
        lines += ["property float nx", "property float ny", "property float nz"]
    if m.colors:
        lines += ["property uchar red", "property uchar green", "property uchar blue"]
    lines += ["element face %d" % len(m.triangles), "property list uchar int vertex_indices", "end_header"]
    return "\n".join(lines) + "\n"


def write_ply_ascii(m, path):
    with open(path, "w") as f:
        f.write(ply_header(m, "ascii"))
        for i, p in enumerate(m.positions):
            fields = ["%.5f %.5f %.5f" % p]
            if m.normals:
                fields.append("%.6f %.6f %.6f" % m.normals[i])
            if m.colors:
                fields.append("%d %d %d" % m.colors[i])
            f.write(" ".join(fields) + "\n")
        for t in m.triangles:
            f.write("3 %d %d %d\n" % t)


def write_ply_binary(m, path):
    with open(path, "wb") as f:
        f.write(ply_header(m, "binary_little_endian").encode())
        for i, p in enumerate(m.positions):
            f.write(struct.pack("<3f", *p))
            if m.normals:
                f.write(struct.pack("<3f", *m.normals[i]))
            if m.colors:
                f.write(struct.pack("<3B", *m.colors[i]))
        for t in m.triangles:
            f.write(struct.pack("<B3i", 3, *t))


def write_stl_binary(m, path):
    with open(path, "wb") as f:
        f.write(b"binary STL written by normal_meshes.py".ljust(80, b" "))
        f.write(struct.pack("<I", len(m.triangles)))
        for t in m.triangles:
            f.write(struct.pack("<3f", *facet_normal(m, t)))
            for i in t:
                f.write(struct.pack("<3f", *m.positions[i]))
            f.write(struct.pack("<H", 0))


def write_stl_ascii(m, path):
    with open(path, "w") as f:
        f.write("solid normal_meshes\n")
        for t in m.triangles:
            f.write("  facet normal %.6e %.6e %.6e\n    outer loop\n" % facet_normal(m, t))
            for i in t:
                f.write("      vertex %.6e %.6e %.6e\n" % m.positions[i])
            f.write("    endloop\n  endfacet\n")
        f.write("endsolid normal_meshes\n")


# ---- Cameras ----------------------------------------------------------------

def camera(lo, hi, azimuth_deg, elevation_deg, up="z", fov_deg=40.0, fill=1.0):
    """An eye on the sphere around the bounds seen from azimuth and
    elevation (degrees, about the `up` axis), at the distance where the
    bounding sphere spans the vertical field of view divided by `fill`."""
    center = [(a + b) / 2 for a, b in zip(lo, hi)]
    radius = math.sqrt(sum((b - a) ** 2 for a, b in zip(lo, hi))) / 2
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    across = (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az))
    if up == "z":
        direction, up_vec = (across[0], across[1], math.sin(el)), (0, 0, 1)
    else:  # y up
        direction, up_vec = (across[0], math.sin(el), across[1]), (0, 1, 0)
    distance = radius / math.tan(math.radians(fov_deg) / 2) / fill
    eye = [c + distance * d for c, d in zip(center, direction)]
    return {"eye": eye, "target": center, "up": list(up_vec), "fov": fov_deg,
            "near": max(distance - 1.5 * radius, distance * 0.01), "far": distance + 1.5 * radius}


def bounds_of_obj(path):
    lo, hi = [1e300] * 3, [-1e300] * 3
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                p = [float(w) for w in line.split()[1:4]]
                lo = [min(a, b) for a, b in zip(lo, p)]
                hi = [max(a, b) for a, b in zip(hi, p)]
    return lo, hi


def write_all(out):
    """Writes the generated meshes into `out`; returns one entry per file:
    name, path, what it is, whether the file carries normals, and a camera."""
    cases = []

    def case(name, mesh, writer, what, view):
        path = os.path.join(out, name)
        writer(mesh, path)
        lo, hi = mesh.bounds()
        cases.append({"name": name, "path": path, "what": what, "normals": bool(mesh.normals),
                      "camera": camera(lo, hi, *view)})

    case("sphere.ply", bumpy_sphere(0.05, (0.3, -0.2, 1.1)), write_ply_binary,
         "bumpy closed sphere, 10 cm, binary PLY, no normals", (30, 25, "z", 40, 1.15))
    case("sphere.stl", bumpy_sphere(1.5, (-40.0, 25.0, 3.0), 3), write_stl_ascii,
         "bumpy closed sphere, 3 m, ascii STL (facet normals only)", (-70, 15, "z", 40, 1.15))
    cad = cad_part()
    case("cad.stl", cad, write_stl_binary, "boxes and cylinders in mm far from the origin, binary STL",
         (-40, 35, "z", 40, 1.1))
    case("cad.obj", cad, write_obj, "the same part as OBJ, corners and rims shared, no normals",
         (-40, 35, "z", 40, 1.1))
    case("terrain.ply", terrain(100.0, 120), write_ply_ascii, "open height field, 100 m, ascii PLY, no normals",
         (20, 35, "z", 40, 1.3))
    case("torus.obj", torus(0.3, 0.1, 72, 36), write_obj, "torus with its vertex normals, OBJ",
         (10, 40, "z", 40, 1.3))
    case("vase.ply", vase(1.2, 64, 48), write_ply_binary, "open surface of revolution with vertex colours, "
         "binary PLY, no normals", (60, 30, "z", 40, 1.05))
    case("vase.obj", vase(1.2, 64, 48), write_obj, "the same vase as OBJ with vertex colours (v x y z r g b)",
         (60, 30, "z", 40, 1.05))
    return cases


# The models of ../shared/data/models, each with a view: (azimuth,
# elevation, up axis, field of view, fill) as camera() takes them.
SHARED_MODELS = (
    ("stanford-bunny.obj", "the Stanford bunny (a scan, 15 cm, Y up), OBJ, no normals", (70, 20, "y", 40, 1.3)),
    ("spot.obj", "Keenan Crane's cow Spot (smooth, Y up), OBJ, no normals", (35, 25, "y", 40, 1.2)),
    ("fandisk.obj", "the fandisk (a CAD part with sharp creases), OBJ, no normals", (-60, 40, "z", 40, 0.95)),
)


def shared_models(models_dir):
    """The entries for the models of ../shared that are in `models_dir`,
    and the names of those that are not."""
    found, missing = [], []
    for name, what, view in SHARED_MODELS:
        path = os.path.join(models_dir, name)
        if not os.path.exists(path):
            missing.append(name)
            continue
        lo, hi = bounds_of_obj(path)
        found.append({"name": name, "path": path, "what": what, "normals": False, "camera": camera(lo, hi, *view)})
    return found, missing


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: normal_meshes.py DIR")
    os.makedirs(sys.argv[1], exist_ok=True)
    print(json.dumps(write_all(sys.argv[1]), indent=1))
