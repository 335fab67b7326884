"""The README's main command, on a small scene and a short path: it writes
mosaics, the full-resolution wall image of the last frame, the statistics
CSV and a summary with zero tile skew."""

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
