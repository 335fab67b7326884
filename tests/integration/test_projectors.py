"""Projector walls: two overlapping projectors (config/projectors_2_small.json:
320x200 pixels each, overlapping by 40, edge-blended with curve 2 at gamma
2.2) as two real headless tile servers, drawing the plant along its orbit.

- The frusta stay exact in the overlap: the tiles side by side equal the
  reference renderer's image of the whole wall (600x200) within the stitching
  test's tolerance, and in the overlap both projectors drew the same picture.
- What each projector shows (tile<N>_seq<S>_projected.png, its blend applied)
  summed in light (values to the power 2.2, added) equals the unblended
  reference. Allowed: the light of the overlap within 1% of the reference's,
  and at most 0.5% of its pixels more than one step off once the light is
  back to a value (each projector rounds its own value; where the two tiles'
  rasterizing differs from the reference's, as in the stitching test, a
  pixel is off by more).
- It can fail: the unblended tiles summed in light make the overlap twice as
  bright (ratio 2 within 1%), and nothing outside it changes.
- The servers' own sum of the projected tiles, wall_seq<S>_lit.png (the wall
  as its projectors light it), equals the test's within one step."""

import os
import subprocess
from harness import *

wall = config("projectors_2_small.json")
path = config("paths/plant_orbit.path")
scene = ["--triangles", "200000", "--seed", "3"]
rate = 1.0
frames = [0, 6]
width, height, tile_w, overlap_x = 600, 200, 320, 280  # tile 1 starts at x = 280

out = tmpdir("projectors")
port = free_port()
client = start_client(port, wall, out, "--path", path, "--rate", str(rate), "--frames", "8",
                      "--capture-frames", ",".join(map(str, frames)), "--mosaic-every", "0")
servers = start_servers(port, wall, 2, *scene, "--capture-dir", out)
check(wait(client, 300, "client") == 0, "client finished")
check(wait(servers, 60, "servers") == 0, "servers exited")


def light_sum(reference, tiles):
    cmd = [os.path.join(BIN, "test_light_sum"), "2.2", reference]
    for image, x in tiles:
        cmd += [image, str(x), "0"]
    print("+ " + " ".join(cmd), flush=True)
    run = subprocess.run(cmd, capture_output=True, text=True)
    print(run.stdout + run.stderr, end="")
    check(run.returncode == 0, "test_light_sum read the images")
    return {line.split()[0]: float(line.split()[1]) for line in run.stdout.splitlines()}


for k in frames:
    seq = k + 1
    tiles = [os.path.join(out, "tile%d_seq%06d.png" % (t, seq)) for t in range(2)]
    projected = [os.path.join(out, "tile%d_seq%06d_projected.png" % (t, seq)) for t in range(2)]
    lit = os.path.join(out, "wall_seq%06d_lit.png" % seq)
    for f in tiles + projected + [lit]:
        check(os.path.exists(f), "frame %d: %s written" % (k, os.path.basename(f)))
    ref = os.path.join(out, "reference_%d.png" % k)
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, *scene, "--path", path, "--frame", str(k),
           "--rate", str(rate), "--output", ref]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "reference render of frame %d" % k)

    over = differing_pixels(os.path.join(out, "wall_seq%06d.png" % seq), ref)
    total = width * height
    check(over[0.003] <= 0.002 * total and over[0.05] <= 0.0002 * total,
          "frame %d: the tiles stitch to the whole-wall image, overlap included (%d pixels differ)" % (k, over[0.003]))
    cuts = []
    for t, x in ((0, overlap_x), (1, 0)):
        cut = os.path.join(out, "overlap%d_%d.png" % (t, k))
        check(subprocess.run(["oiiotool", tiles[t], "--cut", "40x200+%d+0" % x, "--origin", "+0+0", "-o",
                              cut]).returncode == 0, "tile %d's overlap cut" % t)
        cuts.append(cut)
    same = differing_pixels(cuts[0], cuts[1])
    check(same[0.003] <= 0.002 * 40 * 200, "frame %d: both projectors drew the same picture in the overlap" % k)

    blended = light_sum(ref, [(projected[0], 0), (projected[1], overlap_x)])
    check(abs(blended["overlap_light_ratio"] - 1.0) <= 0.01 and abs(blended["single_light_ratio"] - 1.0) <= 0.01,
          "frame %d: the blended projectors add up in light to the reference" % k)
    check(blended["overlap_over_one_step"] <= 0.005 and blended["single_over_one_step"] <= 0.002,
          "frame %d: summed in light, within one step of the reference" % k)
    unblended = light_sum(ref, [(tiles[0], 0), (tiles[1], overlap_x)])
    check(abs(unblended["overlap_light_ratio"] - 2.0) <= 0.02 and abs(unblended["single_light_ratio"] - 1.0) <= 0.01,
          "frame %d: without the blend the overlap is twice as bright (negative control)" % k)
    servers_sum = light_sum(lit, [(projected[0], 0), (projected[1], overlap_x)])
    check(servers_sum["overlap_largest"] <= 1.0 and servers_sum["single_largest"] <= 1.0,
          "frame %d: the servers' lit wall is the projected tiles summed in light" % k)
