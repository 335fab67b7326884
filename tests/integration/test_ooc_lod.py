"""Levels of detail on the wall (DESIGN invariant 1 with LOD): 4 headless
tile servers draw a dataset with --lod on --error-px 2, frustum culling only
and --fetch-wait-ms large (every frame waits for the levels it wants). The
level of a node is chosen from the whole wall's pixel density, so the tiles
side by side must be the image tessera-render --lod-error-px 2 draws of the
whole wall with the same selection; a tile that chose from its own size
would differ along the seams. Checked per captured frame:

- the gathered wall (the tiles side by side) against the whole-wall
  reference, and on their own the strips 8 pixels wide across the vertical
  and the horizontal seam, with the stitching tolerance of test_stitching.py
  (0.2% of pixels differing by a step or more, 0.02% by more than 0.05,
  in a strip at least 2 pixels; measured here: 0 to 4 pixels of the wall
  differ, by one step);
- each tile's triangle count in stats.csv equal to what the reference's
  selection gives for that tile's sub-frustum (the same selection, so
  exactly equal; --cone-culling off, so that the main pass draws every
  level chosen: by default leaves facing away leave it, test_ooc_cones.py);
- that LOD drew fewer triangles than the finest levels of the same tiles
  (measured 60-70% of them; allowed at most 85%). The bound on the on-screen
  error of each node is unit-tested in tests/selection;
- that every tile frame reports its back pass (--back-faces auto, the
  default) in stats.csv: a count over everything on frame 0, then a slice
  or a drawn pass.

  test_ooc_lod.py [gl|embree]   the renderer of the tiles and of the references
With embree the tiles ray-trace their levels (one BVH a level, built by the
fetch threads) and the references are tessera-render --renderer embree; the
back-face statistics are the whole-tile probe's (a count on probe frames,
none between them).

The dataset is the isosurface generator's (iso:60000:1), not the plant: the
plant's coarser levels carry errors of metres (thin pipes collapse), so at 2
pixels along this orbit its tiles choose coarser levels for under 3% of the
triangles and the test would not see LOD at all. Negative controls: the wall
and its seam strips against the finest-level reference (LOD changed the
image), and the wall against another camera's reference."""

import os
import re
import subprocess
import sys
from harness import *

renderer = sys.argv[1] if len(sys.argv) > 1 else "gl"

wall = config("wall_2x2_small.json")
path = config("paths/plant_orbit.path")
rate = 1.0
frames = [0, 2, 4]
error_px = "2"
wall_w, wall_h = 640, 512

out = tmpdir("ooc_lod" if renderer == "gl" else "ooc_lod_" + renderer)
dataset = build_dataset(out, "iso:60000:1", "iso.tess")

port = free_port()
log_path = os.path.join(out, "servers.log")
with open(log_path, "w") as log:
    client = start_client(port, wall, out, "--path", path, "--rate", str(rate), "--frames", str(frames[-1] + 1),
                          "--capture-frames", ",".join(map(str, frames)), "--mosaic-every", "0")
    servers = start_servers(port, wall, 4, "--renderer", renderer, "--dataset", dataset, "--lod", "on",
                            "--error-px", error_px,
                            "--visibility", "frustum", "--cone-culling", "off", "--fetch-wait-ms", "60000", "--capture-dir", out,
                            log=log)
    check(wait(client, 300, "client") == 0, "client finished")
    check(wait(servers, 60, "servers") == 0, "servers exited")
print(open(log_path).read())
check("levels of detail on" in open(log_path).read(), "the servers draw with levels of detail")
stats = {(int(r["frame"]), int(r["tile"])): r for r in read_stats(out)}
# Back faces as the servers choose by default (--back-faces auto,
# render/back_faces.h): every frame ends with a back pass that counts
# them, over everything on frame 0, then one slice a frame (or everything
# drawn, after one found them), and stats.csv says which and what it found.
# Ray-traced tiles probe the whole tile on frame 0 and every few frames.
for (k, t), row in sorted(stats.items()):
    back_pass, back_pixels = int(row["back_pass"]), int(row["back_pixels"])
    if renderer == "gl":
        ok = back_pixels >= 0 and back_pass in ((2,) if k == 0 else (1, 3))
    else:
        ok = back_pass in ((2, 3) if k == 0 else (0, 2, 3)) and (back_pixels >= 0) == (back_pass != 0)
    check(ok, "frame %d tile %d: back pass %d (0 none, 1 slice, 2 counted everything, 3 drawn), %d pixels" %
          (k, t, back_pass, back_pixels))


def render(k, image, *options):
    """Draws the reference; returns its per-tile lines: tile -> (x, y, triangles, finest triangles)."""
    cmd = [os.path.join(BIN, "tessera-render"), "--renderer", renderer, "--wall", wall, "--dataset", dataset,
           "--path", path,
           "--frame", str(k), "--rate", str(rate), "--output", image, *options]
    print("+ " + " ".join(cmd), flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True)
    print(r.stdout + r.stderr, end="")
    check(r.returncode == 0, "reference render " + os.path.basename(image))
    tiles = {}
    for m in re.finditer(r"tile (\d+) at pixel (\d+),(\d+) \(\d+x\d+\): (\d+) triangles in \d+ node levels "
                         r"with LOD, (\d+) at the finest level", r.stdout):
        tiles[int(m.group(1))] = tuple(int(g) for g in m.groups()[1:])
    return tiles


def strips(image, name):
    return seam_strips(image, name, out, wall_w, wall_h)


within = within_stitching


def within_tolerance(a, b, pixels, what, big_floor=0):
    check(within(a, b, pixels, big_floor, what), what + ": within the stitching tolerance")


# A strip of 4096 pixels would allow no pixel at all by more than 0.05, yet a
# pixel centre on a triangle edge may round either way between a tile's
# frustum and the whole wall's (a clang build differed at one such pixel of a
# seam, by 0.34). The strips allow 2; a seam drawn from other levels differs
# along its length (the control at the end: the finest levels' strips).
STRIP_BIG_FLOOR = 2


for k in frames:
    seq = k + 1
    tiled = os.path.join(out, "wall_seq%06d.png" % seq)
    check(os.path.exists(tiled), "gathered wall image of frame %d exists" % k)
    ref = os.path.join(out, "reference_lod_%d.png" % k)
    tiles = render(k, ref, "--lod-error-px", error_px)
    check(sorted(tiles) == [0, 1, 2, 3], "the reference reports what each tile draws")
    within_tolerance(tiled, ref, wall_w * wall_h, "frame %d, whole wall" % k)
    for (name, a, pixels), (_, b, _) in zip(strips(tiled, "wall_%d" % k), strips(ref, "reference_lod_%d" % k)):
        within_tolerance(a, b, pixels, "frame %d, %s seam" % (k, name), STRIP_BIG_FLOOR)
    lod_total = finest_total = 0
    for t in range(4):
        _, _, drawn, finest = tiles[t]
        row = stats[(k, t)]
        check(int(row["stalls"]) == 0, "frame %d tile %d drew every level it wanted" % (k, t))
        check(int(row["triangles"]) == drawn, "frame %d tile %d drew the reference's %d triangles (stats: %s)" %
              (k, t, drawn, row["triangles"]))
        lod_total += drawn
        finest_total += finest
    share = lod_total / finest_total
    print("frame %d: the tiles drew %d triangles with LOD at %s px, %d at the finest level (%.1f%%)" %
          (k, lod_total, error_px, finest_total, 100 * share))
    check(share <= 0.85, "frame %d: levels of detail cut the triangles drawn" % k)

finest_ref = os.path.join(out, "reference_finest_%d.png" % frames[0])
render(frames[0], finest_ref)
coarse = differing_pixels(os.path.join(out, "wall_seq%06d.png" % (frames[0] + 1)), finest_ref)
print("LOD at %s px against the finest levels: %d pixels differ, %d by more than 0.05" %
      (error_px, coarse[0.003], coarse[0.05]))
check(coarse[0.003] / (wall_w * wall_h) > 0.002, "the finest-level image is outside the tolerance (LOD is visible)")
first_wall = os.path.join(out, "wall_seq%06d.png" % (frames[0] + 1))
for (name, a, pixels), (_, b, _) in zip(strips(first_wall, "wall_%d" % frames[0]),
                                        strips(finest_ref, "reference_finest_%d" % frames[0])):
    check(not within(a, b, pixels, STRIP_BIG_FLOOR, "frame %d, %s seam against the finest levels" % (frames[0], name)),
          "the finest levels' %s seam strip is outside the strips' tolerance" % name)
wrong = differing_pixels(os.path.join(out, "wall_seq%06d.png" % (frames[0] + 1)),
                         os.path.join(out, "reference_lod_%d.png" % frames[1]))
check(wrong[0.05] / (wall_w * wall_h) > 0.01, "a different camera's image is far outside the tolerance")
