"""Invariant 2, one frame, one camera: 4 tile servers under mpiexec and the
real client on loopback. Every tile's drawn camera sequence number agrees at
every swap, both when the client waits for the wall (lockstep, 120 frames)
and when it streams cameras faster than the wall draws (realtime, 10 s),
where the ranks' newest cameras differ and only the per-frame agreement
keeps them together.

  test_one_frame_one_camera.py [gl|embree]    the tiles' renderer (default gl)

Ray-traced headless tiles make no OpenGL context: with embree the servers
run with EGL unable to find any driver (__EGL_VENDOR_LIBRARY_FILENAMES names
a file that does not exist), and, as the control, a GL server started the
same way fails at start naming its platform."""

import os
import subprocess
import sys
from harness import *

renderer = sys.argv[1] if len(sys.argv) > 1 else "gl"
wall = config("wall_2x2_small.json")
if renderer == "embree":
    os.environ["__EGL_VENDOR_LIBRARY_FILENAMES"] = os.path.join(tmpdir("no_egl"), "no_such_vendor.json")
scene = ["--triangles", "20000", "--thumb-factor", "4", "--renderer", renderer]

# Realtime streams for 10 s: the wall draws only while cameras come (each
# tile takes the newest), so the stream's length and the machine's speed set
# how many frames are drawn (about 300 here, 170 under AddressSanitizer,
# fewer on a loaded machine): at least 50 are asked for.
for pace, rate, frames in (("lockstep", 30, 120), ("realtime", 200, 2000)):
    out = tmpdir("sync_" + pace + ("" if renderer == "gl" else "_" + renderer))
    port = free_port()
    client = start_client(port, wall, out, "--path", config("paths/plant_orbit.path"), "--rate", str(rate),
                          "--frames", str(frames), "--pace", pace, "--mosaic-every", "0")
    servers = start_servers(port, wall, 4, *scene)
    check(wait(client, 300, "client (%s)" % pace) == 0, "%s: client finished" % pace)
    check(wait(servers, 60, "servers") == 0, "%s: servers exited cleanly after the quit message" % pace)
    rows = read_stats(out)
    drawn = seqs_by_frame(rows)
    print("%s: %d frames drawn, %d stats rows" % (pace, len(drawn), len(rows)))
    wanted = 100 if pace == "lockstep" else 50
    check(len(drawn) >= wanted, "%s: at least %d frames drawn (%d)" % (pace, wanted, len(drawn)))
    bad = skewed_frames(rows, 4)
    check(not bad, "%s: every tile drew the same camera at every swap (first bad: %s)" % (pace, bad[:3]))
    seqs = [next(iter(s.values())) for _, s in sorted(drawn.items())]
    check(all(a < b for a, b in zip(seqs, seqs[1:])), "%s: drawn cameras strictly increase" % pace)
    check(seqs[-1] == frames, "%s: the last camera (%d) was drawn (%d)" % (pace, frames, seqs[-1]))
    if pace == "lockstep":
        check(seqs == list(range(1, frames + 1)), "lockstep: every camera drawn exactly once")
    summary = read_summary(out)
    check(summary.get("tile_skew") == 0, "%s: client summary reports tile skew 0" % pace)

if renderer == "embree":
    r = subprocess.run([MPIEXEC, "-n", "4", os.path.join(BIN, "tessera-server"), "--wall", wall, "--client",
                        "127.0.0.1:%d" % free_port(), "--triangles", "2000"], capture_output=True, text=True,
                       timeout=120)
    print(r.stderr)
    check(r.returncode == 1 and "headless EGL (surfaceless) platform:" in r.stderr,
          "control: a GL server without an EGL driver fails at start, naming its platform (status %d)" % r.returncode)
