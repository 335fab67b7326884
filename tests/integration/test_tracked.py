"""A tracked viewer and passive stereo, with real ranks.

1. A head path replayed through the wall (config/paths/head_sway.path on the
   2x2 wall of 320x256 tiles, 4 ranks): the tiles of each captured frame,
   each drawn from the head's eye, stitch to tessera-render's whole-wall
   image from the same head at the same time (the stitching test's
   tolerance). It can fail: the untracked reference of the same camera is
   far outside it.
2. A live head over UDP (tessera-client --head-udp): while the path plays,
   this test sends the head's pose as datagrams, and one malformed one; the
   last frame equals tessera-render --head of that pose, and the client
   reports the malformed datagram dropped.
3. Passive stereo (config/stereo_2x1_small.json: two screens, a tile for
   each eye on each, 4 ranks): every tile equals tessera-render's image of
   that tile (its own eye), both eyes of a screen drew the same camera in
   every frame (the statistics), and the two eyes' images differ."""

import os
import socket
import subprocess
import threading
import time
from harness import *

path = config("paths/plant_orbit.path")
heads = config("paths/head_sway.path")
scene = ["--triangles", "200000", "--seed", "3"]
rate = 1.0


def reference(out, wall, name, *extra):
    ref = os.path.join(out, name)
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, *scene, "--path", path, "--rate", str(rate),
           "--output", ref, *extra]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "reference %s" % name)
    return ref


def stitches(image, ref, total, what):
    over = differing_pixels(image, ref)
    check(over[0.003] <= 0.002 * total and over[0.05] <= 0.0002 * total,
          "%s (%d of %d pixels differ)" % (what, over[0.003], total))


# 1. The head path.
wall = config("wall_2x2_small.json")
total = 640 * 512
out = tmpdir("tracked")
frames = [0, 5, 9]
port = free_port()
client = start_client(port, wall, out, "--path", path, "--rate", str(rate), "--frames", "10", "--head-path", heads,
                      "--capture-frames", ",".join(map(str, frames)), "--mosaic-every", "0")
servers = start_servers(port, wall, 4, *scene, "--capture-dir", out)
check(wait(client, 300, "client") == 0, "client played the path with the head path")
check(wait(servers, 60, "servers") == 0, "servers exited")
check(not skewed_frames(read_stats(out), 4), "the tiles agree on every frame")
for k in frames:
    tiled = os.path.join(out, "wall_seq%06d.png" % (k + 1))
    ref = reference(out, wall, "reference_%d.png" % k, "--frame", str(k), "--head-path", heads)
    stitches(tiled, ref, total, "frame %d: the tracked tiles stitch to the whole wall seen from the head" % k)
untracked = reference(out, wall, "untracked_9.png", "--frame", "9")
wrong = differing_pixels(os.path.join(out, "wall_seq%06d.png" % 10), untracked)
check(wrong[0.05] > 0.01 * total, "the untracked view of the same camera is far outside the tolerance")

# 2. Live head poses over UDP.
out = tmpdir("tracked_udp")
head_port = free_port()
port = free_port()
pose = "0.35 0.9 1.0"
log_path = os.path.join(out, "client.log")
log = open(log_path, "w")
client = start_client(port, wall, out, "--path", path, "--rate", str(rate), "--frames", "6", "--capture-last",
                      "--head-udp", "127.0.0.1:%d" % head_port, "--mosaic-every", "0", log=log)
sending = True


def send_poses():
    # Only once the client listens (a datagram before would be lost, and with
    # it the malformed one this test counts on).
    deadline = time.time() + 60
    while time.time() < deadline and "listening for UDP datagrams" not in open(log_path).read():
        time.sleep(0.05)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(b"not a pose", ("127.0.0.1", head_port))
        while sending:
            s.sendto(pose.encode(), ("127.0.0.1", head_port))
            time.sleep(0.02)


sender = threading.Thread(target=send_poses)
sender.start()
servers = start_servers(port, wall, 4, *scene, "--capture-dir", out)
status = wait(client, 300, "client")
sending = False
sender.join()
log.close()
with open(log_path) as f:
    client_log = f.read()
print(client_log)
check(status == 0, "client played the path with live head poses")
check(wait(servers, 60, "servers") == 0, "servers exited")
check("1 malformed dropped" in client_log, "the client dropped the malformed datagram and said so")
ref = reference(out, wall, "reference_udp.png", "--frame", "5", "--head", pose.replace(" ", ","))
stitches(os.path.join(out, "wall_seq%06d.png" % 6), ref, total, "the last frame is seen from the head sent")

# 3. Passive stereo.
wall = config("stereo_2x1_small.json")
out = tmpdir("tracked_stereo")
port = free_port()
client = start_client(port, wall, out, "--path", path, "--rate", str(rate), "--frames", "4", "--capture-last",
                      "--mosaic-every", "0")
servers = start_servers(port, wall, 4, *scene, "--capture-dir", out)
check(wait(client, 300, "client") == 0, "client drove the stereo wall")
check(wait(servers, 60, "servers") == 0, "servers exited")
check(not skewed_frames(read_stats(out), 4), "both eyes of each screen drew the same camera in every frame")
for t in range(4):
    ref = reference(out, wall, "reference_tile%d.png" % t, "--frame", "3", "--tile", str(t))
    stitches(os.path.join(out, "tile%d_seq%06d.png" % (t, 4)), ref, 320 * 256,
             "tile %d equals the reference of its own eye" % t)
for eye, name in (("left", "wall_seq%06d.png" % 4), ("right", "wall_seq%06d_right.png" % 4)):
    ref = reference(out, wall, "reference_%s.png" % eye, "--frame", "3", "--stereo-eye", eye)
    stitches(os.path.join(out, name), ref, 640 * 256, "the %s eye's screens stitch" % eye)
eyes = differing_pixels(os.path.join(out, "tile0_seq%06d.png" % 4), os.path.join(out, "tile1_seq%06d.png" % 4))
check(eyes[0.05] > 0.001 * 320 * 256, "the two eyes' images differ (%d pixels by more than 0.05)" % eyes[0.05])

# 4. Tiles that show both eyes: side by side, one above the other, and
# quad-buffered (headless here: packed side by side instead, and said so).
out = tmpdir("tracked_layouts")
wall = os.path.join(out, "layouts.json")
with open(wall, "w") as f:
    f.write("""{"name": "three stereo layouts", "wall": {"bottom_left_m": [-1.2, 0, 0], "bottom_right_m": [1.2, 0, 0],
      "top_left_m": [-1.2, 0.64, 0], "columns": 3, "rows": 1, "tile_pixels": [320, 256]},
      "tiles": [{"column": 0, "row": 0, "stereo_layout": "side_by_side"},
                {"column": 1, "row": 0, "stereo_layout": "top_bottom"},
                {"column": 2, "row": 0, "stereo_layout": "quad_buffer"}]}""")
port = free_port()
server_log_path = os.path.join(out, "servers.log")
server_log = open(server_log_path, "w")
client = start_client(port, wall, out, "--path", path, "--rate", str(rate), "--frames", "4", "--capture-last",
                      "--mosaic-every", "0")
servers = start_servers(port, wall, 3, *scene, "--capture-dir", out, log=server_log)
check(wait(client, 300, "client") == 0, "client drove the tiles that show both eyes")
check(wait(servers, 60, "servers") == 0, "servers exited")
server_log.close()
with open(server_log_path) as f:
    check("[tile 2] headless: no quad-buffered stereo; the eyes are packed side by side instead" in f.read(),
          "the headless quad-buffered tile says it packs the eyes side by side")
halves = {0: [("160x256+0+0", "160,256"), ("160x256+160+0", "160,256")],
          1: [("320x128+0+0", "320,128"), ("320x128+0+128", "320,128")],
          2: [("160x256+0+0", "160,256"), ("160x256+160+0", "160,256")]}
for t, parts in halves.items():
    capture = os.path.join(out, "tile%d_seq%06d.png" % (t, 4))
    for (cut, size), eye in zip(parts, ("left", "right")):
        half = os.path.join(out, "tile%d_%s.png" % (t, eye))
        check(subprocess.run(["oiiotool", capture, "--cut", cut, "--origin", "+0+0", "-o", half]).returncode == 0,
              "tile %d's %s eye cut" % (t, eye))
        ref = reference(out, wall, "reference_tile%d_%s.png" % (t, eye), "--frame", "3", "--tile", str(t),
                        "--stereo-eye", eye, "--tile-pixels", size)
        w, h = map(int, size.split(","))
        stitches(half, ref, w * h, "tile %d's %s half is its %s eye" % (t, eye, eye))
swapped = differing_pixels(os.path.join(out, "tile0_left.png"), os.path.join(out, "reference_tile0_right.png"))
check(swapped[0.05] > 0.001 * 160 * 256, "a half against the other eye's reference differs (%d pixels)" % swapped[0.05])
