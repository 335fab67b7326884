"""Invariant 1, stitching: 4 headless tile servers on a bezel-free 2x2 wall
capture their tiles; the tiles side by side (the gathered wall image) equal
the reference renderer's image of the whole wall at full resolution for the
same camera, culling and scene.

Tolerance, and why one is needed: a tile's projection is the whole wall's
projection scaled and shifted in NDC, computed in double and rounded once to
float, but llvmpipe rasterizes in each framebuffer's own fixed-point window
coordinates and interpolates depth and colour from its own origin. So an
edge, or two nearly equal depths, that pass within rounding of a pixel centre
can fall the other way in one of the two images; everywhere else the pixels
are identical. (Drawing each tile with the whole-wall projection and a
shifted viewport does not remove it either.) Measured: 0.03-0.05% of pixels
differ at all on this 640x512 wall, 0.08% on the 2560x2048 wall, isolated
single pixels. Allowed: 0.2% of pixels differing by one step or more, 0.02%
by more than 12 steps (0.05).

  test_stitching.py [gl|embree]    the renderer of the tiles and of the reference (default gl)

Ray-traced (embree), a pixel is the ray through its centre, whose direction
each tile computes in double from its own sub-frustum and rounds once to
float, as the whole wall's image does from the wall's frustum: the two
directions differ by a rounding at most, so a pixel can differ only where
its ray grazes an edge. Measured: no pixel differs at all in these frames;
allowed: 0.02% of the pixels differing by one step or more. Each tile's
sub-frustum shifted by a hundredth of a pixel fails it (frame 0: 4.5% of
the pixels differ, 0.24% by more than 0.05)."""

import os
import subprocess
import sys
from harness import *

renderer = sys.argv[1] if len(sys.argv) > 1 else "gl"
wall = config("wall_2x2_small.json")
path = config("paths/plant_orbit.path")
scene = ["--triangles", "200000", "--seed", "3", "--renderer", renderer]
rate = 1.0
frames = [0, 4, 9]
any_allowed = 0.002 if renderer == "gl" else 0.0002

out = tmpdir("stitching" if renderer == "gl" else "stitching_" + renderer)
port = free_port()
client = start_client(port, wall, out, "--path", path, "--rate", str(rate), "--frames", "10",
                      "--capture-frames", ",".join(map(str, frames)), "--mosaic-every", "0")
servers = start_servers(port, wall, 4, *scene, "--capture-dir", out)
check(wait(client, 300, "client") == 0, "client finished")
check(wait(servers, 60, "servers") == 0, "servers exited")



worst = 0.0
for k in frames:
    seq = k + 1
    tiled = os.path.join(out, "wall_seq%06d.png" % seq)
    check(os.path.exists(tiled), "gathered wall image of frame %d exists" % k)
    for t in range(4):
        check(os.path.exists(os.path.join(out, "tile%d_seq%06d.png" % (t, seq))), "tile %d of frame %d" % (t, k))
    ref = os.path.join(out, "reference_%d.png" % k)
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, *scene, "--path", path, "--frame", str(k),
           "--rate", str(rate), "--output", ref]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "reference render of frame %d" % k)
    over = differing_pixels(tiled, ref)
    total = 320 * 256 * 4
    any_share, big_share = over[0.003] / total, over[0.05] / total
    worst = max(worst, any_share)
    print("frame %d: %d of %d pixels differ (%.4f%%), %d by more than 0.05" % (k, over[0.003], total,
          100 * any_share, over[0.05]))
    check(any_share <= any_allowed and big_share <= 0.0002,
          "frame %d: tiles stitch to the whole-wall image (within the stated tolerance)" % k)
# The comparison can fail: the wall of frame 0 against the reference of frame 4.
wrong = differing_pixels(os.path.join(out, "wall_seq%06d.png" % 1), os.path.join(out, "reference_4.png"))
check(wrong[0.05] / (320 * 256 * 4) > 0.01, "a different camera's image is far outside the tolerance")
print("worst share of differing pixels: %.4f%%" % (100 * worst))
