"""The README's main command, on a small scene and a short path: it writes
mosaics, the full-resolution wall image of the last frame, the statistics
CSV and a summary with zero tile skew. The wall image of the last frame
(frame 19 of config/paths/plant_flythrough.path at run_wall.sh's 10 Hz)
equals tessera-render's image of the whole wall for that camera, within
the stitching tolerance of test_stitching.py, and the first frame's
reference is far outside it (negative control)."""

import glob
import os
import subprocess
from harness import *

out = tmpdir("main_command")
cmd = [os.path.join(SOURCE, "scripts", "run_wall.sh"), "--wall", config("wall_2x2_small.json"),
       "--triangles", "50000", "--frames", "20", "--out", out, "--port", str(free_port()), "--mosaic-every", "5"]
print("+ " + " ".join(cmd), flush=True)
r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=dict(os.environ))
print(r.stdout)
print(r.stderr)
check(r.returncode == 0, "run_wall.sh succeeded")
check(len(glob.glob(os.path.join(out, "mosaic_*.png"))) >= 4, "mosaic PNGs written")
check(os.path.exists(os.path.join(out, "wall_last_frame.png")), "full-resolution wall image of the last frame")
rows = read_stats(out)
check(len(rows) == 4 * 20, "one statistics row per tile per frame (%d)" % len(rows))
check(read_summary(out)["tile_skew"] == 0, "summary: tile skew 0")
for word in ("frames", "median", "95", "barrier", "skew"):
    check(word in r.stdout.lower(), "summary mentions " + word)

wall_image = os.path.join(out, "wall_last_frame.png")


def reference(frame):
    image = os.path.join(out, "reference_%d.png" % frame)
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", config("wall_2x2_small.json"), "--triangles", "50000",
           "--path", config("paths/plant_flythrough.path"), "--frame", str(frame), "--rate", "10", "--output", image]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "reference render of frame %d" % frame)
    return image


wall_pixels = 640 * 512
over = differing_pixels(wall_image, reference(19))
check(over[0.003] / wall_pixels <= 0.002 and over[0.05] / wall_pixels <= 0.0002,
      "the last frame's wall image equals the whole wall drawn by tessera-render (%d pixels differ, %d by more than "
      "0.05)" % (over[0.003], over[0.05]))
wrong = differing_pixels(wall_image, reference(0))
check(wrong[0.05] / wall_pixels > 0.01, "the first frame's reference is far outside the tolerance")
