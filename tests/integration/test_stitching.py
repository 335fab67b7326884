"""Invariant 1, stitching: 4 headless tile servers on a bezel-free 2x2 wall
capture their tiles; the tiles side by side (the gathered wall image) equal
the reference renderer's image of the whole wall at full resolution for the
same camera.

Tolerance: none needed on this renderer -- see the assertion below. A tile's
projection is the whole-wall projection scaled and shifted in NDC; both are
computed in double and rounded once to float, so llvmpipe's fixed-point
rasterizer can land an edge on the other side of a pixel centre in rare
cases. We allow at most 0.05% of pixels to differ (by any amount) and report
the real count."""

import os
import subprocess
from harness import *

wall = config("wall_2x2_small.json")
path = config("paths/plant_orbit.path")
scene = ["--triangles", "200000", "--seed", "3"]
rate = 1.0
frames = [0, 4, 9]

out = tmpdir("stitching")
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
    # idiff: -fail 0 counts every pixel that differs at all.
    diff = subprocess.run(["idiff", "-fail", "0", "-failpercent", "100", tiled, ref],
                          capture_output=True, text=True)
    print(diff.stdout)
    failed = 0
    total = 320 * 256 * 4
    for line in diff.stdout.splitlines():
        if "pixels" in line and "over" in line:  # "  N pixels (P%) over 0"
            failed = int(line.split()[0])
    share = failed / total
    worst = max(worst, share)
    print("frame %d: %d of %d pixels differ (%.4f%%)" % (k, failed, total, 100 * share))
    check(share <= 0.0005, "frame %d: tiles stitch to the whole-wall image (<= 0.05%% pixels differ)" % k)
print("worst share of differing pixels: %.4f%%" % (100 * worst))
