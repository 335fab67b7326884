"""Normal-cone culling on one-sided data: 4 headless tile servers draw a
dataset built from an open roof (two slopes of 45 degrees meeting at a
ridge, each face wound to face up and out), every leaf at level 0 (--lod
off), with --fetch-wait-ms large so that each frame is complete.

The camera path holds two cameras:
- "below" (frames 0-2): under the roof, looking up at it. Every leaf faces
  away from the eye, so every face is a back face, and all of it is seen.
- "beside" (frames 3-25): low beside the left slope. The right slope faces
  away and is hidden behind the left one.

Checked, with the defaults (--cone-culling auto, --back-faces auto):
- the servers say normal-cone culling works with the back-face probe, and
  after 24 frames how many selected triangles faced away;
- "below" (frame 2) equals the dataset drawn whole with both sides
  (tessera-render --dataset --back-faces draw): the leaves that face away
  left the main pass, but the back pass probed them, found them and drew
  them;
- "beside" (frame 25, after the calm frames) equals the same reference, and
  the tiles' main passes drew fewer triangles than with --cone-culling off,
  which draws the same image (the right slope's leaves were left out);
- "below" and "beside" equal the roof file drawn in memory as well
  (tessera-render --mesh, both sides), not only another dataset render
  (same decoder, same node renderer): the roof has no normals, and a
  dataset that stores none draws it unlit, which the dataset reference
  shares;
- negative control: --cone-culling on (as for data known to be one-sided)
  leaves "below" empty, so the comparison can fail.
The tolerance is test_ooc_conservative.py's against the dataset drawn whole:
0.2% of pixels differing by a step or more, 0.02% by more than 0.05.
Against the mesh drawn in memory it is test_mesh_normals.py's: 0.2% of
pixels by more than 0.05 (the dataset's 16-bit positions and 8-bit normals
move edges by a fraction of a pixel and shades by a step or two). Seen from
below and beside, the headlight meets the slopes at 30 to 70 degrees from
their normals, so lit and unlit differ over the whole roof."""

import os
import subprocess
from harness import *

wall = config("wall_2x2_small.json")
wall_pixels = 640 * 512
out = tmpdir("ooc_cones")

# The roof: x in [-10, 10], y in [-10, 10], ridge at x = 0, z = 10.
n = 40
obj = os.path.join(out, "roof.obj")
with open(obj, "w") as f:
    f.write("# an open roof, faces wound counter-clockwise seen from above the slopes\n")
    for slope in (0, 1):
        for j in range(n + 1):
            for i in range(n + 1):
                x = -10.0 + 10.0 * i / n + 10.0 * slope
                z = x + 10.0 if slope == 0 else 10.0 - x
                f.write("v %.6f %.6f %.6f\n" % (x, -10.0 + 20.0 * j / n, z))
    for slope in (0, 1):
        base = 1 + slope * (n + 1) * (n + 1)
        for j in range(n):
            for i in range(n):
                a, b = base + j * (n + 1) + i, base + j * (n + 1) + i + 1
                c, d = b + n + 1, a + n + 1
                f.write("f %d %d %d\nf %d %d %d\n" % (a, b, c, a, c, d))
dataset = os.path.join(out, "roof.tess")
cmd = [os.path.join(BIN, "tessera-build"), obj, "-o", dataset, "--max-triangles-per-leaf", "400"]
print("+ " + " ".join(cmd), flush=True)
check(subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode == 0, "dataset built from the roof")

below = ["0", "-28", "-12", "0", "0", "6", "0", "0", "1", "60"]
beside = ["-30", "0", "2", "0", "0", "5", "0", "0", "1", "50"]
frames = 26
path = os.path.join(out, "held.path")
write_held_path(path, [["-"] + (below if k < 3 else beside) for k in range(frames)],
                "under the roof, then beside its left slope")
captured = [2, frames - 1]
# The held cameras are drawn with the settings given, not refined at rest.
common = ["--dataset", dataset, "--lod", "off", "--fetch-wait-ms", "60000", "--refine-at-rest", "off"]


def run(name, *args):
    d = os.path.join(out, name)
    os.makedirs(d)
    log = play_captured(d, wall, path, captured, *common, *args)
    triangles = {}
    for r in read_stats(d):
        k = int(r["frame"])
        triangles[k] = triangles.get(k, 0) + int(r["triangles"])
    return d, log, triangles


def reference(k):
    image = os.path.join(out, "reference_%d.png" % k)
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, "--dataset", dataset, "--path", path, "--frame",
           str(k), "--rate", "1", "--back-faces", "draw", "--output", image]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "reference render of frame %d" % k)
    return image


def mesh_reference(k):
    image = os.path.join(out, "mesh_reference_%d.png" % k)
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, "--mesh", obj, "--path", path, "--frame", str(k),
           "--rate", "1", "--back-faces", "draw", "--output", image]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "in-memory reference render of frame %d" % k)
    return image


def matches_mesh(d, k, what):
    over = differing_pixels(os.path.join(d, "wall_seq%06d.png" % (k + 1)), mesh_reference(k))
    big_share = over[0.05] / wall_pixels
    print("%s, frame %d, against the mesh in memory: %.4f%% of pixels differ, %.4f%% by more than 0.05" %
          (what, k, 100 * over[0.003] / wall_pixels, 100 * big_share))
    return big_share <= 0.002


def matches(d, k, what):
    over = differing_pixels(os.path.join(d, "wall_seq%06d.png" % (k + 1)), reference(k))
    any_share, big_share = over[0.003] / wall_pixels, over[0.05] / wall_pixels
    print("%s, frame %d: %.4f%% of pixels differ, %.4f%% by more than 0.05" %
          (what, k, 100 * any_share, 100 * big_share))
    return any_share <= 0.002 and big_share <= 0.0002, over[0.05]


auto_dir, auto_log, auto_tris = run("auto")
check("normal-cone culling with the back-face probe" in auto_log,
      "the servers say normal-cone culling works with the back-face probe")
check("normal-cone culling: over 24 frames" in auto_log, "and report after 24 frames what faced away")
for k, what in ((2, "below"), (frames - 1, "beside")):
    ok, _ = matches(auto_dir, k, "auto, " + what)
    check(ok, "%s (frame %d) equals the dataset drawn whole with both sides" % (what, k))
    check(matches_mesh(auto_dir, k, "auto, " + what),
          "%s (frame %d) equals the roof file drawn in memory with both sides (tessera-render --mesh)" % (what, k))

off_dir, off_log, off_tris = run("off", "--cone-culling", "off")
check("normal-cone culling off: as asked" in off_log, "--cone-culling off is reported")
ok, _ = matches(off_dir, frames - 1, "off, beside")
check(ok, "without normal cones, beside equals the reference too")
k = frames - 1
print("beside, triangles the 4 main passes drew: %d with auto, %d without cones" % (auto_tris[k], off_tris[k]))
check(0 < auto_tris[k] < 0.8 * off_tris[k], "auto left the right slope's leaves out of the main pass")

on_dir, on_log, _ = run("on", "--cone-culling", "on")
check("normal-cone culling on: as asked" in on_log, "--cone-culling on is reported")
ok, big = matches(on_dir, 2, "on, below")
check(not ok and big > 0.1 * wall_pixels,
      "negative control: culling by cone without the probe leaves the roof seen from below undrawn "
      "(%d pixels off by more than 0.05)" % big)
