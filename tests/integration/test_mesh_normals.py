"""One picture in memory and out of core (DESIGN invariant 8) for meshes as
users bring them, most of them without normals: for each mesh file F,
tessera-render --mesh F and tessera-render --dataset D, D built by
tessera-build from F, draw the same camera on a 320x256 wall of one tile,
and must differ in at most 0.2% of the pixels by more than 0.05 in some
channel (0..1). Both paths light every vertex with the headlight, so a mesh
without normals must get the same normals (one rule, area- and
angle-weighted with a crease angle) whether the reader in memory or the
builder computes them; a dataset without them draws unlit, a flat
silhouette.

The meshes (normal_meshes.py writes them, deterministically, at test time):
a bumpy closed sphere 10 cm across (binary PLY) and one 3 m across (ascii
STL: facet normals only), a part of boxes and
cylinders in millimetres far from the origin (binary STL, which has facet
normals only and whose corners the in-memory reader welds, and the same
part as OBJ with shared corners), an open height field 100 m across (ascii
PLY), a torus with its own normals (OBJ) and a vase with vertex colours
(binary PLY); and the models of ../shared/data/models (the Stanford bunny, a
scan; Spot, a smooth cow; the fandisk, a CAD part with sharp creases; all
OBJ without normals) when that directory is there (TESSERA_MODELS_DIR
overrides where to look), else those cases are skipped with a message.
tests/input/mesh_reader_test.cpp parses the shared models; this is
where they are built and drawn.

Each camera sees its mesh obliquely (the headlight then lights its faces at
many angles, so lit and unlit differ) and has it in at least 20% of the
pixels (checked). Negative control, for every mesh: the dataset built with
--normals none (no normals stored: drawn unlit) is outside the tolerance.
The share of differing pixels of each mesh is printed, with the control's.
Tolerance: the builder quantizes positions to 16 bits of a node box and
normals to 8-bit octahedral, so edges move by a fraction of a pixel and
shades by a step or two; 0.2% of the pixels by more than 0.05 leaves room
for the edge pixels that took the other surface. Measured here: at most
0.002% (2 pixels of the bunny), the controls 20-35%; a dataset built with
another crease angle than the image in memory (5 or 180 degrees against
the default 40) is outside it for the bunny, Spot, the STL sphere and, at
180, the fandisk and the CAD part (0.3-12%)."""

import json
import os
import subprocess
import sys
import time

from harness import *
import normal_meshes

TOLERANCE_SHARE = 0.002   # of the pixels,
TOLERANCE_STEP = 0.05     # by more than this in some channel (0..1)
MIN_MODEL_SHARE = 0.20    # of the pixels not sky
SKY = (26, 31, 38)        # the renderers' clear colour in RGBA8

out = tmpdir("mesh_normals")
wall = os.path.join(out, "wall_1x1.json")
with open(wall, "w") as f:
    json.dump({"name": "one 320x256 tile", "wall": {"bottom_left_m": [-0.4, 0, 0], "bottom_right_m": [0.4, 0, 0],
                                                   "top_left_m": [-0.4, 0.64, 0], "columns": 1, "rows": 1,
                                                   "tile_pixels": [320, 256]}}, f)

cases = normal_meshes.write_all(out)
models = os.environ.get("TESSERA_MODELS_DIR") or os.path.join(SOURCE, "..", "shared", "data", "models")
shared, missing = normal_meshes.shared_models(models)
cases = shared + cases
for name in missing:
    print("SKIP (one case): %s not found in %s (../shared/data/models)" % (name, models))

build_help = subprocess.run([os.path.join(BIN, "tessera-build"), "--help"], capture_output=True, text=True).stdout
has_normals_option = "--normals" in build_help


def run(cmd, what):
    print("+ " + " ".join(cmd), flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        print(r.stdout + r.stderr)
    check(r.returncode == 0, what)
    return r.stdout


def build(case, name, *options):
    dataset = os.path.join(out, name)
    run([os.path.join(BIN, "tessera-build"), case["path"], "-o", dataset, "--max-triangles-per-leaf", "1000",
         "--threads", "2", "--no-visibility", *options], "dataset %s built from %s" % (name, case["name"]))
    return dataset


def render(case, image, source):
    cam = case["camera"]
    vec = lambda v: "--%s=%s" % (v[0], ",".join("%.9g" % x for x in v[1]))
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, *source, vec(("eye", cam["eye"])),
           vec(("target", cam["target"])), vec(("up", cam["up"])), "--fov", str(cam["fov"]),
           "--near", "%.9g" % cam["near"], "--far", "%.9g" % cam["far"], "--output", image]
    run(cmd, "rendered " + os.path.basename(image))
    return image


def read_ppm(path):
    """(width, height, bytes) of a binary 8-bit PPM (P6) as OpenImageIO writes it."""
    with open(path, "rb") as f:
        data = f.read()
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos)
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    magic, width, height, maxval = fields[0], int(fields[1]), int(fields[2]), int(fields[3])
    if magic != b"P6" or maxval != 255:
        fail("%s: expected a binary 8-bit PPM, found %s with maximum %d" % (path, magic, maxval))
    pixels = data[pos + 1:]
    if len(pixels) != 3 * width * height:
        fail("%s: %d bytes of pixels for %dx%d" % (path, len(pixels), width, height))
    return width, height, pixels


def differing_share(a, b):
    """The share of pixels of images a and b whose largest channel difference exceeds TOLERANCE_STEP."""
    wa, ha, pa = read_ppm(a)
    wb, hb, pb = read_ppm(b)
    check((wa, ha) == (wb, hb), "%s and %s are both %dx%d" % (os.path.basename(a), os.path.basename(b), wa, ha))
    limit = TOLERANCE_STEP * 255
    over = 0
    for i in range(0, len(pa), 3):
        if (abs(pa[i] - pb[i]) > limit or abs(pa[i + 1] - pb[i + 1]) > limit or abs(pa[i + 2] - pb[i + 2]) > limit):
            over += 1
    return over / (wa * ha)


def model_share(image):
    w, h, p = read_ppm(image)
    sky = sum(1 for i in range(0, len(p), 3)
              if abs(p[i] - SKY[0]) <= 1 and abs(p[i + 1] - SKY[1]) <= 1 and abs(p[i + 2] - SKY[2]) <= 1)
    return 1.0 - sky / (w * h)


start = time.time()
figures = []
failures = []
for case in cases:
    stem = case["name"].replace(".", "_")
    print("\n== %s: %s" % (case["name"], case["what"]), flush=True)
    memory = render(case, os.path.join(out, stem + "_mesh.ppm"), ["--mesh", case["path"]])
    dataset = build(case, stem + ".tess")
    out_of_core = render(case, os.path.join(out, stem + "_dataset.ppm"), ["--dataset", dataset])
    covered = model_share(memory)
    check(covered >= MIN_MODEL_SHARE, "%s: the model is in %.1f%% of the pixels (at least %.0f%%)" %
          (case["name"], 100 * covered, 100 * MIN_MODEL_SHARE))
    share = differing_share(memory, out_of_core)
    print("%s: --mesh against --dataset: %.3f%% of pixels differ by more than %.2f" %
          (case["name"], 100 * share, TOLERANCE_STEP), flush=True)
    control = None
    if has_normals_option:
        unlit = build(case, stem + "_none.tess", "--normals", "none")
        control = differing_share(memory, render(case, os.path.join(out, stem + "_none.ppm"), ["--dataset", unlit]))
        print("%s: negative control, --normals none: %.3f%% of pixels differ by more than %.2f" %
              (case["name"], 100 * control, TOLERANCE_STEP), flush=True)
    figures.append((case["name"], covered, share, control))
    if share > TOLERANCE_SHARE:
        failures.append("%s: %.3f%% of pixels differ by more than %.2f (at most %.1f%%)" %
                        (case["name"], 100 * share, TOLERANCE_STEP, 100 * TOLERANCE_SHARE))
    if control is not None and control <= TOLERANCE_SHARE:
        failures.append("%s: the negative control (--normals none) is within the tolerance (%.3f%%): "
                        "the comparison cannot see missing normals here" % (case["name"], 100 * control))

print("\nmesh                  model   --mesh vs --dataset   vs --normals none")
for name, covered, share, control in figures:
    print("%-20s %6.1f%%   %8.3f%%             %s" % (name, 100 * covered, 100 * share,
                                                    "%8.3f%%" % (100 * control) if control is not None else "(no option)"))
print("%d meshes in %.1f s" % (len(figures), time.time() - start))
if not has_normals_option:
    failures.append("tessera-build has no --normals option: the negative control (--normals none) cannot run")
for f in failures:
    print("FAIL: " + f)
check(not failures, "every mesh draws the same in memory and out of core, and every control fails")
