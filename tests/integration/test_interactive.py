"""The interactive client on an X display (Xvfb in CI): it opens its mosaic
window, sends a first camera, and a held W key (sent with xdotool) flies the
camera forward, so the wall draws a stream of new frames; SIGTERM closes the
client, which tells the servers to quit (--quit-servers-on-exit). The flight
is recorded (--record-path) as a camera path whose eye moved forward.
With no path the first camera is the view that fits the scene (the first
keyframe of the orbit tessera-render --write-path generates for it), and the
R key after the flight brings the camera back to it."""

import os
import shutil
import signal
import subprocess
import sys
import time
from harness import *

if not os.environ.get("DISPLAY"):
    print("SKIP: no X display (DISPLAY unset); scripts/test.sh runs the suite under xvfb-run")
    sys.exit(77)
if not shutil.which("xdotool"):
    print("SKIP: xdotool not installed (scripts/setup.sh installs it)")
    sys.exit(77)

wall = config("wall_2x2_small.json")
out = tmpdir("interactive")
port = free_port()
recorded = os.path.join(out, "flight.path")
client = start_client(port, wall, out, "--interactive", "--quit-servers-on-exit", "--record-path", recorded)
servers = start_servers(port, wall, 4, "--triangles", "20000", "--thumb-factor", "2")


def frames_drawn():
    try:
        return len(seqs_by_frame(read_stats(out)))
    except (FileNotFoundError, KeyError):
        return 0


deadline = time.time() + 120
while frames_drawn() < 1 and time.time() < deadline:
    time.sleep(0.2)
check(frames_drawn() >= 1, "the wall drew the interactive client's first camera")

found = subprocess.run(["xdotool", "search", "--name", "Tessera"], capture_output=True, text=True)
windows = found.stdout.split()
check(bool(windows), "the client's mosaic window is on the display")
before = frames_drawn()
for wid in windows:
    subprocess.run(["xdotool", "keydown", "--window", wid, "w"])
time.sleep(2.0)
for wid in windows:
    subprocess.run(["xdotool", "keyup", "--window", wid, "w"])
time.sleep(0.5)
after = frames_drawn()
print("frames drawn before the key: %d, after: %d" % (before, after))
check(after >= before + 5, "holding W flew the camera: the wall drew new frames")
# R: back to the fitted view (one new camera).
for wid in windows:
    subprocess.run(["xdotool", "key", "--window", wid, "r"])
deadline = time.time() + 30
while frames_drawn() <= after and time.time() < deadline:
    time.sleep(0.2)
check(frames_drawn() > after, "R sent a new camera: the wall drew it")
time.sleep(0.5)
check(not skewed_frames(read_stats(out), 4), "interactive frames agree across tiles")

client.send_signal(signal.SIGTERM)
check(wait(client, 60, "interactive client") == 130, "SIGTERM ends the interactive client with status 130")
check(wait(servers, 60, "servers") == 0, "servers quit when the interactive client closed")

keys = []
with open(recorded) as f:
    for line in f:
        line = line.split("#")[0].split()
        if line:
            keys.append([float(v) for v in line])
print("recorded %d keyframes over %.1f s" % (len(keys), keys[-1][0] - keys[0][0] if keys else 0))
check(len(keys) >= 5 and all(len(k) == 11 for k in keys), "the flight was recorded as keyframes of 11 numbers")
check(all(b[0] > a[0] for a, b in zip(keys, keys[1:])), "recorded times increase strictly")
def eye_distance(a, b):
    return sum((a[i] - b[i]) ** 2 for i in (1, 2, 3)) ** 0.5


moved = max(eye_distance(k, keys[0]) for k in keys)
check(moved > 1.0, "the recorded eye moved with the W key (%.1f m)" % moved)

# The start and the re-fit are the fitted view: the first keyframe of the
# scene's generated orbit for this wall (written to 17 digits; recorded to
# the micrometre).
orbit = os.path.join(out, "orbit.path")
check(subprocess.run([os.path.join(BIN, "tessera-render"), "--wall", wall, "--triangles", "20000",
                      "--write-path", orbit]).returncode == 0, "tessera-render wrote the scene's orbit")
fitted = [float(v) for v in path_keys(orbit)[0]]
print("fitted eye %s, first recorded %s, last recorded %s" % (fitted[1:4], keys[0][1:4], keys[-1][1:4]))
check(eye_distance(keys[0], fitted) < 1e-5, "the interactive client started from the fitted view")
check(eye_distance(keys[-1], fitted) < 1e-5, "R brought the camera back to the fitted view (%.1f m away before)" % moved)
