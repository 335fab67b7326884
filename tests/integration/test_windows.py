"""The real-wall variant: each tile in its own GLFW window on an X display
(Xvfb in CI), swapping after the shared barrier. The windowed tiles' capture
of the last frame must equal the headless reference render of the whole
wall, within the stitching test's tolerance."""

import os
import subprocess
import sys
from harness import *

if not os.environ.get("DISPLAY"):
    print("SKIP: no X display (DISPLAY unset); scripts/test.sh runs the suite under xvfb-run")
    sys.exit(77)

wall = config("wall_1x2_windows.json")
out = tmpdir("windows")
port = free_port()
client = start_client(port, wall, out, "--path", config("paths/plant_orbit.path"), "--frames", "15",
                      "--capture-last")
scene = ["--triangles", "50000"]
servers = start_servers(port, wall, 2, *scene, "--display", "window", "--capture-dir", out)
check(wait(client, 300, "client") == 0, "client drove two windowed tiles")
check(wait(servers, 60, "servers") == 0, "windowed servers exited")
check(not skewed_frames(read_stats(out), 2), "windowed tiles agree on every frame")
captured = os.path.join(out, "wall_seq000015.png")
check(os.path.exists(captured), "windowed wall captured")
ref = os.path.join(out, "reference.png")
check(subprocess.run([os.path.join(BIN, "tessera-render"), "--wall", wall, *scene, "--path",
                      config("paths/plant_orbit.path"), "--frame", "14", "--rate", "30", "--output", ref]).returncode == 0,
      "reference render of the last frame")
over = differing_pixels(captured, ref)
total = 640 * 256
print("windowed capture vs reference: %d of %d pixels differ, %d by more than 0.05" % (over[0.003], total, over[0.05]))
check(over[0.003] <= 0.002 * total and over[0.05] <= 0.0002 * total, "windowed tiles equal the reference render")
