"""Late draws under a frame-rate cap: a node whose wanted level is not
resident when the selection reaches it is drawn at the end of the frame,
once its level arrived within the time the cap leaves, instead of coarser or
not at all.

4 headless tile servers draw a dataset of the plant (every leaf at level 0,
--lod off; conservative visibility; --prefetch off, so that each new camera
finds leaves it has not read) along nine cameras of the exterior orbit, 40
degrees apart, one per frame, every frame captured. Two runs:

- --max-fps 1: every frame after the cold start drew levels late (stats:
  late_draws > 0), at least 6 of those 8 frames have no stall on any tile
  (measured here: all 8; a loaded machine may miss the slack now and then),
  and each stall-free wall image equals the dataset drawn whole by
  tessera-render --dataset within the stitching tolerance of
  test_ooc_conservative.py (0.2% of pixels differing by a step or more,
  0.02% by more than 0.05). Drawing late must not lose what the box tests
  would have hidden behind it, nor hide anything. Each of those references
  is itself checked against the in-memory plant drawn by tessera-render
  --triangles --seed (the tolerance of test_ooc_conservative.py for 16-bit
  positions and 8-bit normals: 8% of pixels differing by a step, 0.1% by
  more than 0.05; measured here: 2.9-5.6% and 0.010-0.019%), so that the
  dataset is not checked only against itself.
- no cap and no fetch wait (negative control): the same cameras stall (the
  frame has no time to wait in), nothing is drawn late, and a stalled frame's
  image is outside the tolerance."""

import os
import subprocess
from harness import *

wall = config("wall_2x2_small.json")
orbit = config("paths/plant_orbit.path")
wall_pixels = 640 * 512

out = tmpdir("ooc_late")
dataset = build_dataset(out, "plant:60000:1", "plant.tess")
path = os.path.join(out, "orbit.path")
write_held_path(path, path_keys(orbit)[:9], "the first nine keys of plant_orbit.path, one per frame")
frames = list(range(9))
common = ["--dataset", dataset, "--visibility", "conservative", "--lod", "off", "--prefetch", "off"]


def run(name, *extra):
    run_out = os.path.join(out, name)
    os.makedirs(run_out)
    log = play_captured(run_out, wall, path, frames, *common, *extra)
    check("visibility conservative" in log, "%s: the servers use conservative visibility" % name)
    per_frame = {}
    for r in read_stats(run_out):
        f = per_frame.setdefault(int(r["frame"]), {"stalls": 0, "late": 0})
        f["stalls"] += int(r["stalls"])
        f["late"] += int(r["late_draws"])
    for k in frames:
        print("%s frame %d: %d stalls, %d late draws" % (name, k, per_frame[k]["stalls"], per_frame[k]["late"]))
    return run_out, per_frame


def reference(k):
    image = os.path.join(out, "reference_%d.png" % k)
    if not os.path.exists(image):
        cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, "--dataset", dataset, "--path", path,
               "--frame", str(k), "--rate", "1", "--output", image]
        print("+ " + " ".join(cmd), flush=True)
        check(subprocess.run(cmd).returncode == 0, "reference render of frame %d" % k)
        memory = os.path.join(out, "reference_memory_%d.png" % k)
        cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, "--triangles", "60000", "--seed", "1", "--path",
               path, "--frame", str(k), "--rate", "1", "--output", memory]
        print("+ " + " ".join(cmd), flush=True)
        check(subprocess.run(cmd).returncode == 0, "in-memory render of frame %d" % k)
        over = differing_pixels(image, memory)
        check(over[0.003] / wall_pixels <= 0.08 and over[0.05] / wall_pixels <= 0.001,
              "frame %d: the dataset drawn whole equals the in-memory plant (%.2f%% of pixels differ, %.3f%% by "
              "more than 0.05)" % (k, 100 * over[0.003] / wall_pixels, 100 * over[0.05] / wall_pixels))
    return image


def within_tolerance(run_out, k):
    over = differing_pixels(os.path.join(run_out, "wall_seq%06d.png" % (k + 1)), reference(k))
    any_share, big_share = over[0.003] / wall_pixels, over[0.05] / wall_pixels
    print("%s frame %d: %.4f%% of pixels differ, %.4f%% by more than 0.05" %
          (os.path.basename(run_out), k, 100 * any_share, 100 * big_share))
    return any_share <= 0.002 and big_share <= 0.0002


capped_out, capped = run("capped", "--max-fps", "1")
moving = frames[1:]
clean = [k for k in frames if capped[k]["stalls"] == 0]
check(all(capped[k]["late"] > 0 for k in moving), "capped: every new camera drew levels late")
check(len([k for k in moving if k in clean]) >= 6,
      "capped: at least 6 of the %d new cameras drew every level they wanted (frames %s)" % (len(moving), clean))
for k in clean:
    check(within_tolerance(capped_out, k), "capped: frame %d equals the dataset drawn whole" % k)

free_out, free = run("uncapped")
stalled = [k for k in moving if free[k]["stalls"] > 0]
check(len(stalled) >= len(moving) // 2, "uncapped: the same cameras stall without time to wait (frames %s)" % stalled)
check(all(free[k]["late"] == 0 for k in frames), "uncapped: nothing is drawn late")
check(any(not within_tolerance(free_out, k) for k in stalled),
      "uncapped: a stalled frame is outside the tolerance (the comparison sees missing leaves)")
