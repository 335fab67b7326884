"""Out-of-core correctness: 4 headless tile servers draw a dataset built from
the plant with conservative visibility (cPLP: a triangle budget for the
prioritized front, then image-space box tests until the front is empty),
every leaf at level 0 (--lod off), and --fetch-wait-ms large so that a frame
waits for the geometry it wants. Each gathered wall image must equal the
draw-everything renders of the same camera:

- the dataset drawn whole at level 0 by tessera-render --dataset (the same
  quantized geometry): the stitching tolerance of test_stitching.py, 0.2% of
  pixels differing by one step or more, 0.02% by more than 12 steps (0.05);
  occlusion culling that hid a visible node would break it;
- the in-memory plant drawn by tessera-render --triangles --seed (the input
  itself). The dataset stores positions as 16-bit steps of each node's box
  and normals as 8-bit octahedral pairs, so shading moves by a step on many
  pixels and edges by a fraction of a pixel. Measured: 4.0-4.6% of pixels
  differ by a step or more, 0.01-0.02% by more than 0.05. Allowed: 8% and
  0.1%.

The camera path dwells: each camera is sent twice (frames 2i and 2i+1), and
both frames are captured. No frame may have a tile that drew a node coarser
than wanted or not at all (stats: stalls > 0): the fetch wait covers the
levels the budgeted front wants and those the box tests find visible after
it, since the frame is drawn again once they arrive. A negative control shows the comparison can fail: one camera's wall against
another camera's reference."""

import os
import subprocess
from harness import *

wall = config("wall_2x2_small.json")
orbit = config("paths/plant_orbit.path")
plant = ["--triangles", "60000", "--seed", "1"]
wall_pixels = 640 * 512

out = tmpdir("ooc_conservative")
dataset = build_dataset(out, "plant:60000:1", "plant.tess")

# Three cameras of the exterior orbit, each held for two frames. Frames fall
# on keyframe times (1 Hz), where the spline passes exactly through the key.
keys = path_keys(orbit)
held = [keys[0], keys[4], keys[9]]
path = os.path.join(out, "dwell.path")
write_held_path(path, [k for k in held for _ in range(2)], "cameras of plant_orbit.path, each held for two frames")
frames = list(range(2 * len(held)))

# The held cameras are drawn with the settings given, not refined at rest.
log = play_captured(out, wall, path, frames, "--refine-at-rest", "off", "--dataset", dataset, "--visibility",
                    "conservative", "--lod", "off",
                    "--triangle-budget", "4000", "--fetch-wait-ms", "60000")
check("visibility conservative" in log, "the servers use conservative visibility")

stalls = {}
for r in read_stats(out):
    stalls[int(r["frame"])] = stalls.get(int(r["frame"]), 0) + int(r["stalls"])


def render(k, *source):
    image = os.path.join(out, "reference_%s_%d.png" % ("dataset" if "--dataset" in source else "memory", k))
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, *source, "--path", path, "--frame", str(k),
           "--rate", "1", "--output", image]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "reference render of frame %d" % k)
    return image


compared = 0
worst = {}
for k in frames:
    tiled = os.path.join(out, "wall_seq%06d.png" % (k + 1))
    check(os.path.exists(tiled), "gathered wall image of frame %d exists" % k)
    check(stalls[k] == 0, "frame %d: the tiles drew every level they wanted (%d stalls)" % (k, stalls[k]))
    for ref, any_max, big_max, what in ((render(k, "--dataset", dataset), 0.002, 0.0002, "the dataset drawn whole"),
                                        (render(k, *plant), 0.08, 0.001, "the in-memory plant")):
        over = differing_pixels(tiled, ref)
        any_share, big_share = over[0.003] / wall_pixels, over[0.05] / wall_pixels
        print("frame %d against %s: %.4f%% of pixels differ, %.4f%% by more than 0.05" %
              (k, what, 100 * any_share, 100 * big_share))
        w = worst.get(what, (0.0, 0.0))
        worst[what] = (max(w[0], any_share), max(w[1], big_share))
        check(any_share <= any_max and big_share <= big_max,
              "frame %d equals %s within the stated tolerance" % (k, what))
    compared += 1
check(compared == len(frames), "%d captured frames compared" % compared)
for what, (any_share, big_share) in worst.items():
    print("worst against %s: %.4f%% of pixels differ, %.4f%% by more than 0.05" %
          (what, 100 * any_share, 100 * big_share))

wrong = differing_pixels(os.path.join(out, "wall_seq%06d.png" % 2), os.path.join(out, "reference_dataset_3.png"))
check(wrong[0.05] / wall_pixels > 0.01, "a different camera's image is far outside the tolerance")
