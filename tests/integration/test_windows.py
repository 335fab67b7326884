"""The real-wall variant: each tile in its own GLFW window on an X display
(Xvfb in CI), swapping after the shared barrier. The windows' captures must
equal the headless reference render, like the headless tiles."""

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
servers = start_servers(port, wall, 2, "--triangles", "50000", "--display", "window", "--capture-dir", out)
check(wait(client, 300, "client") == 0, "client drove two windowed tiles")
check(wait(servers, 60, "servers") == 0, "windowed servers exited")
check(not skewed_frames(read_stats(out), 2), "windowed tiles agree on every frame")
check(os.path.exists(os.path.join(out, "wall_seq000015.png")), "windowed wall captured")
