"""Out of core, a camera seen again: 4 headless tile servers draw a plant
dataset with conservative visibility from camera A (two frames), then four
other cameras, then A again (two frames), with a GPU arena too small to keep
A's levels while the others are drawn and a CPU cache that keeps them all,
and --fetch-wait-ms large. Back at A the levels come from the CPU cache
(stats: cache hits, no demand reads) and are uploaded while the frame is
drawn, some of them when the box tests find them visible. Checked:

- no frame has a stall (a node drawn coarser than wanted or not at all):
  every frame waits for what it wants and draws it, however the levels reach
  the arena (read from disk, uploaded past the per-frame upload budget, or
  taken from the CPU cache in the middle of the box tests);
- the return to A took levels from the CPU cache (cache hits > 0) without
  reading the disk: the arena had let them go and the cache had kept them;
- the wall drawn back at A equals the wall drawn at A first (the same levels
  and the same selection: at most 0.02% of pixels differ, by at most one
  step), and another camera's wall differs from it (negative control);
- and both equal what they should show, not only each other: the dataset
  drawn whole at A by tessera-render --dataset (the stitching tolerance of
  test_stitching.py), which in turn equals the in-memory plant drawn by
  tessera-render --triangles --seed (the tolerance of
  test_ooc_conservative.py for 16-bit positions and 8-bit normals: 8% of
  pixels differing by a step, 0.1% by more than 0.05; measured here:
  3.5% and 0.013%).

The upload budget per frame is a tenth of a MiB, under what one frame
uploads, so a frame only completes by waiting and drawing again."""

import os
import subprocess
from harness import *

wall = config("wall_2x2_small.json")
flythrough = config("paths/plant_flythrough.path")
wall_pixels = 640 * 512

out = tmpdir("ooc_revisit")
dataset = build_dataset(out, "plant:400000:1", "plant.tess")

# Keys of the interior walk, each looking at a different part of the plant:
# A is the first. Frames fall on whole seconds, where the spline passes
# exactly through the keys.
keys = path_keys(flythrough)
order = [0, 0, 2, 4, 6, 8, 0, 0]
back = [6, 7]  # the frames back at A
path = os.path.join(out, "revisit.path")
write_held_path(path, [keys[k] for k in order], "keys %s of plant_flythrough.path" % order)
frames = list(range(len(order)))

# The held cameras are drawn with the settings given, not refined at rest.
play_captured(out, wall, path, frames, "--refine-at-rest", "off", "--dataset", dataset, "--visibility",
              "conservative", "--lod", "off",
              "--triangle-budget", "4000", "--gpu-mb", "8", "--cache-mb", "64", "--upload-mb-per-frame", "0.1",
              "--prefetch", "off", "--fetch-wait-ms", "60000")

per_frame = {}
for r in read_stats(out):
    f = per_frame.setdefault(int(r["frame"]), {"stalls": 0, "hits": 0, "demand": 0, "triangles": 0})
    f["stalls"] += int(r["stalls"])
    f["hits"] += int(r["cache_hits"])
    f["demand"] += int(r["bytes_demand"])
    f["triangles"] += int(r["triangles"])
for k in frames:
    print("frame %d: %s" % (k, per_frame[k]))
for k in frames:
    check(per_frame[k]["stalls"] == 0, "frame %d drew every level it wanted (no stalls)" % k)
hits = per_frame[back[0]]["hits"]
check(hits > 0, "back at camera A, levels came from the CPU cache (%d hits)" % hits)
check(all(per_frame[k]["demand"] == 0 for k in back), "back at camera A, nothing was read from disk")

walls = {k: os.path.join(out, "wall_seq%06d.png" % (k + 1)) for k in frames}
for k in frames:
    check(os.path.exists(walls[k]), "gathered wall image of frame %d exists" % k)
same = differing_pixels(walls[0], walls[back[0]])
check(same[0.003] / wall_pixels <= 0.0002 and same[0.05] == 0,
      "camera A drawn again equals its first drawing (%d pixels differ)" % same[0.003])
other = differing_pixels(walls[0], walls[2])
check(other[0.05] / wall_pixels > 0.01, "another camera's wall is far from camera A's")


def reference(*source):
    image = os.path.join(out, "reference_%s.png" % ("dataset" if "--dataset" in source else "memory"))
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, *source, "--path", path, "--frame", "0", "--rate",
           "1", "--output", image]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "reference render of camera A")
    return image


whole = reference("--dataset", dataset)
for k in (0, back[0]):
    over = differing_pixels(walls[k], whole)
    check(over[0.003] / wall_pixels <= 0.002 and over[0.05] / wall_pixels <= 0.0002,
          "frame %d equals the dataset drawn whole at camera A (%d pixels differ, %d by more than 0.05)" %
          (k, over[0.003], over[0.05]))
memory = differing_pixels(whole, reference("--triangles", "400000", "--seed", "1"))
check(memory[0.003] / wall_pixels <= 0.08 and memory[0.05] / wall_pixels <= 0.001,
      "the dataset drawn whole equals the in-memory plant at camera A (%.2f%% of pixels differ, %.3f%% by more "
      "than 0.05)" % (100 * memory[0.003] / wall_pixels, 100 * memory[0.05] / wall_pixels))
