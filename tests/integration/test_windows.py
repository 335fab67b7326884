"""The real-wall variant: each tile in its own GLFW window on an X display
(Xvfb in CI), swapping after the shared barrier. The windowed tiles' capture
of the last frame must equal the headless reference render of the whole
wall, within the stitching test's tolerance.

And the windows show what the tiles drew: while the tiles draw a camera that
holds still, the X screen is read (test_screen_dump) and each window's
rectangle (position_px of the wall file) is compared with that tile's
capture of the same camera. Measured: identical, both renderers. It can
fail: tile 0's window against tile 1's capture is far outside.

  test_windows.py [gl|embree] [projectors]
      the tiles' renderer (default gl); ray-traced tiles upload each frame
      into a texture that the window blits. With "projectors", the wall is
      config/projectors_2_small.json, two edge-blended projectors
      overlapping by 40 pixels: each window must show what its projector
      shows (tile<N>_seq<S>_projected.png, the blend applied), and it can
      fail: against the unblended capture the overlap differs."""

import json
import os
import subprocess
import sys
import time
from harness import *

renderer = sys.argv[1] if len(sys.argv) > 1 else "gl"
projectors = len(sys.argv) > 2 and sys.argv[2] == "projectors"

if not os.environ.get("DISPLAY"):
    print("SKIP: no X display (DISPLAY unset); scripts/test.sh runs the suite under xvfb-run")
    sys.exit(77)

wall = config("projectors_2_small.json" if projectors else "wall_1x2_windows.json")
with open(wall) as f:
    wall_file = json.load(f)
tile_w, tile_h = wall_file["wall"]["tile_pixels"]
# The whole wall's image: two tiles side by side, or two projectors overlapping by 40 pixels.
wall_w = 2 * tile_w - (40 if projectors else 0)
out = tmpdir(("windows" if renderer == "gl" else "windows_" + renderer) + ("_projectors" if projectors else ""))
port = free_port()
client = start_client(port, wall, out, "--path", config("paths/plant_orbit.path"), "--frames", "15",
                      "--capture-last")
scene = ["--triangles", "50000", "--renderer", renderer]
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
total = wall_w * tile_h
print("windowed capture vs reference: %d of %d pixels differ, %d by more than 0.05" % (over[0.003], total, over[0.05]))
check(over[0.003] <= 0.002 * total and over[0.05] <= 0.0002 * total, "windowed tiles equal the reference render")

# What the windows show: a camera held still (the orbit's first keyframe, at
# 0 and 1000 s), the screen read while the tiles draw it, each window
# against its tile's capture of the last frame (the same camera).
still = os.path.join(out, "still.path")
key = path_keys(config("paths/plant_orbit.path"))[0]
with open(still, "w") as f:
    f.write("# the orbit's first camera, held\n0 %s\n1000 %s\n" % (" ".join(key[1:]), " ".join(key[1:])))
shown = os.path.join(out, "still")
os.makedirs(shown)
frames = 400
port = free_port()
client = start_client(port, wall, shown, "--path", still, "--rate", "30", "--frames", str(frames), "--capture-last",
                      "--mosaic-every", "0")
servers = start_servers(port, wall, 2, *scene, "--display", "window", "--capture-dir", shown)
deadline = time.time() + 120
while time.time() < deadline and len(seqs_by_frame(read_stats(shown) if os.path.exists(
        os.path.join(shown, "stats.csv")) else [])) < 20 and client.poll() is None:
    time.sleep(0.1)
screen = os.path.join(shown, "screen.ppm")
dumped = subprocess.run([os.path.join(BIN, "test_screen_dump"), screen], capture_output=True, text=True)
print(dumped.stderr, end="")
check(client.poll() is None, "the screen was read while the tiles still drew (%d frames)" % frames)
check(wait(client, 300, "client") == 0, "client drove the held camera")
check(wait(servers, 60, "servers") == 0, "windowed servers exited")
if dumped.returncode == 2:
    print("SKIP: the X screen is not 8 bits a channel; what the windows show is not compared")
    sys.exit(77)
check(dumped.returncode == 0, "test_screen_dump read the X screen")
tiles = wall_file["tiles"]
suffix = "_projected" if projectors else ""
captures = [os.path.join(shown, "tile%d_seq%06d%s.png" % (t, frames, suffix)) for t in range(2)]
windows = []
pixels = tile_w * tile_h
for t, tile in enumerate(tiles):
    x, y = tile["position_px"]
    window = os.path.join(shown, "window%d.png" % t)
    check(subprocess.run(["oiiotool", screen, "--cut", "%dx%d+%d+%d" % (tile_w, tile_h, x, y), "-o",
                          window]).returncode == 0, "window %d cut from the screen" % t)
    windows.append(window)
    over = differing_pixels(window, captures[t])
    print("window %d against tile %d's capture: %d pixels differ, %d by more than 0.05" % (t, t, over[0.003],
                                                                                         over[0.05]))
    check(over[0.003] <= 0.002 * pixels, "window %d shows what tile %d %s" % (t, t, "projects" if projectors else "drew"))
wrong = differing_pixels(windows[0], captures[1])
check(wrong[0.05] > 0.05 * pixels, "a window against another tile's capture is far outside the tolerance")
if projectors:
    # The blend is on the screen: against the unblended capture, the 40
    # columns of the overlap (an eighth of the window) differ.
    unblended = differing_pixels(windows[0], os.path.join(shown, "tile0_seq%06d.png" % frames))
    check(unblended[0.003] > 0.05 * pixels, "window 0 against the unblended capture differs in the overlap")
