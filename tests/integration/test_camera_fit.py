"""A scene that is not the plant is found: scripts/run_wall.sh --mesh FILE with
no --path plays the orbit the client generates from the bounds tile 0
reports, and the last frame's wall image shows the model in more than 10% of
its pixels (pixels that differ from the background colour). The path it
played (--write-path) is the one tessera-render --write-path generates for the
mesh and for a dataset built from it, byte for byte.

Cases (the first argument):
  generated  a 2 cm box 10^7 m from the origin, written here (needs nothing
             else), in memory and out of core; and the negative control: the
             same box with the plant's fly-through finds nothing (under 1% of
             the pixels) and run_wall.sh warns about it.
  bunny      ../shared/data/models/stanford-bunny.obj (a 15 cm scan near the
             origin); skipped (77) when ../shared is absent
             (TESSERA_MODELS_DIR overrides where the models are)."""

import filecmp
import os
import subprocess
import sys
from harness import *

BACKGROUND = (26, 31, 38)  # render/gl_common.h kBackground (0.10, 0.12, 0.15) in 8 bits


def model_share(png, out):
    """The share of the image's pixels that differ from the background by more
    than 4/255 in some channel."""
    ppm = os.path.join(out, "count.ppm")
    check(subprocess.run(["oiiotool", png, "-d", "uint8", "-o", ppm]).returncode == 0, "converted " + png)
    data = open(ppm, "rb").read()
    tokens, pos = [], 0
    while len(tokens) < 4:  # "P6", width, height, maxval, each followed by one whitespace byte
        while data[pos:pos + 1].isspace():
            pos += 1
        start = pos
        while not data[pos:pos + 1].isspace():
            pos += 1
        tokens.append(data[start:pos])
    pixels = data[pos + 1:]
    width, height = int(tokens[1]), int(tokens[2])
    assert tokens[0] == b"P6" and len(pixels) == width * height * 3
    differ = 0
    for i in range(0, len(pixels), 3):
        if (abs(pixels[i] - BACKGROUND[0]) > 4 or abs(pixels[i + 1] - BACKGROUND[1]) > 4 or
                abs(pixels[i + 2] - BACKGROUND[2]) > 4):
            differ += 1
    return differ / (width * height)


def run_wall(out, *args):
    cmd = [os.path.join(SOURCE, "scripts", "run_wall.sh"), "--wall", config("wall_2x2_small.json"), "--frames",
           "10", "--out", out, "--port", str(free_port()), *args]
    print("+ " + " ".join(cmd), flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=dict(os.environ))
    print(r.stdout)
    print(r.stderr)
    check(r.returncode == 0, "run_wall.sh %s succeeded" % " ".join(args))
    return r


def render_orbit(out, name, *scene):
    path = os.path.join(out, name)
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", config("wall_2x2_small.json"), *scene, "--write-path", path]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "tessera-render wrote the orbit of " + " ".join(scene))
    return path


def found(out, what, r):
    share = model_share(os.path.join(out, "wall_last_frame.png"), out)
    print("%s: the model covers %.1f%% of the last frame's pixels" % (what, 100 * share))
    check(share > 0.10, "%s: the model is in more than 10%% of the last frame's pixels (%.1f%%)" % (what, 100 * share))
    check("shows nothing of the scene" not in r.stderr, "%s: no warning about an empty view" % what)
    check(read_summary(out)["tile_skew"] == 0, "%s: tile skew 0" % what)


def box_obj(path, center, half):
    """A closed box of 12 triangles wound counter-clockwise seen from outside."""
    corners = [(center[0] + sx * half, center[1] + sy * half, center[2] + sz * half)
               for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    # Corner index bits: x 4, y 2, z 1 (1-based in the file).
    quads = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    with open(path, "w") as f:
        f.write("# a %g m box at %s\n" % (2 * half, center))
        for c in corners:
            f.write("v %.17g %.17g %.17g\n" % c)
        for a, b, c, d in quads:
            f.write("f %d %d %d\nf %d %d %d\n" % (a, b, c, a, c, d))


case = sys.argv[1] if len(sys.argv) > 1 else "generated"
out = tmpdir("camera_fit_" + case)

if case == "bunny":
    models = os.environ.get("TESSERA_MODELS_DIR") or os.path.join(SOURCE, "..", "shared", "data", "models")
    bunny = os.path.join(models, "stanford-bunny.obj")
    if not os.path.exists(bunny):
        print("SKIP: %s not found (../shared/data/models is absent; set TESSERA_MODELS_DIR)" % bunny)
        sys.exit(77)
    played = os.path.join(out, "played.path")
    r = run_wall(os.path.join(out, "wall"), "--mesh", bunny, "--write-path", played)
    found(os.path.join(out, "wall"), "the bunny", r)
    check(filecmp.cmp(played, render_orbit(out, "render.path", "--mesh", bunny), shallow=False),
          "the client played the orbit tessera-render --write-path writes for the bunny")
    sys.exit(0)

check(case == "generated", "known case " + case)
mesh = os.path.join(out, "box_far.obj")
box_obj(mesh, (1e7 + 0.3, -5e6 + 0.7, 1234.5), 0.01)

played = os.path.join(out, "played.path")
r = run_wall(os.path.join(out, "memory"), "--mesh", mesh, "--write-path", played)
found(os.path.join(out, "memory"), "the 2 cm box in memory", r)
check(filecmp.cmp(played, render_orbit(out, "render_mesh.path", "--mesh", mesh), shallow=False),
      "the client played the orbit tessera-render --write-path writes for the mesh")

# Out of core: the dataset's bounds are the mesh's, so it flies the same orbit.
dataset = os.path.join(out, "box_far.tess")
cmd = [os.path.join(BIN, "tessera-build"), mesh, "-o", dataset]
print("+ " + " ".join(cmd), flush=True)
check(subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode == 0, "dataset built from the box")
check(filecmp.cmp(played, render_orbit(out, "render_dataset.path", "--dataset", dataset), shallow=False),
      "the dataset's orbit is the mesh's, byte for byte")
played_ooc = os.path.join(out, "played_ooc.path")
r = run_wall(os.path.join(out, "dataset"), "--dataset", dataset, "--write-path", played_ooc)
found(os.path.join(out, "dataset"), "the 2 cm box out of core", r)
check(filecmp.cmp(played, played_ooc, shallow=False), "in memory and out of core flew the same orbit")

# Negative control: the plant's fly-through, as run_wall.sh played for every
# scene before, never sees a 2 cm box 10^7 m away.
r = run_wall(os.path.join(out, "plant_path"), "--mesh", mesh, "--path", config("paths/plant_flythrough.path"))
share = model_share(os.path.join(out, "plant_path", "wall_last_frame.png"), out)
print("negative control: the box covers %.2f%% of the pixels along the plant's path" % (100 * share))
check(share < 0.01, "negative control: the plant's path finds nothing of the box")
check("shows nothing of the scene" in r.stderr, "negative control: run_wall.sh warns that the view is empty")
