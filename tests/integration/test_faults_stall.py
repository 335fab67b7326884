"""A stalled server: rank 2 sleeps 300 ms after drawing each of its frames
30..49 (--inject-stall-ms 300 --inject-stall-frames 30:20
--inject-stall-rank 2). Checks, from stats.csv and the summary:
  - during the stall the other tiles wait for it at the barrier (their
    barrier wait is most of the 300 ms; the stall is long against a tile's
    own work per frame, 64 ms median and 87 ms at the 95th percentile under
    AddressSanitizer here, so that the others' wait shows it in every
    frame), while the stalled tile's draw time
    holds the stall and its barrier wait is the shortest of every frame;
  - the summary names tile 2 as the tile that held the wall back most;
  - after the stall the wall goes back to its earlier frame time;
  - frames never mix cameras.
Also: --help documents the options as a testing aid, and a bad
--inject-stall-frames is refused with a message."""

import os
import subprocess
from harness import *

STALL_MS, FIRST, COUNT, RANK = 300.0, 30, 20, 2
wall = config("wall_2x2_small.json")
path = config("paths/plant_orbit.path")

helptext = subprocess.run([MPIEXEC, "-n", "1", os.path.join(BIN, "tessera-server"), "--help"],
                          capture_output=True, text=True).stdout
check("--inject-stall-ms" in helptext and "--inject-stall-frames" in helptext and "--inject-stall-rank" in helptext
      and "Testing aid" in helptext, "tessera-server --help documents the stall injection as a testing aid")
bad = subprocess.run([MPIEXEC, "-n", "4", os.path.join(BIN, "tessera-server"), "--wall", wall,
                      "--inject-stall-ms", "10", "--inject-stall-frames", "30-20"],
                     capture_output=True, text=True, timeout=60)
check(bad.returncode != 0 and "--inject-stall-frames must be FIRST:COUNT" in bad.stderr,
      "a malformed --inject-stall-frames is refused: %s" % bad.stderr.strip().splitlines()[-1:])

out = tmpdir("faults_stall")
port = free_port()
client = start_client(port, wall, out, "--path", path, "--frames", "90", "--connect-timeout", "120")
servers = start_servers(port, wall, 4, "--triangles", "20000", "--inject-stall-ms", str(STALL_MS),
                        "--inject-stall-frames", "%d:%d" % (FIRST, COUNT), "--inject-stall-rank", str(RANK))
check(wait(client, 300, "client") == 0, "the client played its path through the stall")
check(wait(servers, 60, "servers") == 0, "servers exited on quit")

rows = read_stats(out)
check(not skewed_frames(rows, 4), "every frame reported by all 4 tiles with one camera")
frames = {}
for r in rows:
    frames.setdefault(int(r["frame"]), {})[int(r["tile"])] = r


def value(frame, tile, key):
    return float(frames[frame][tile][key])


others = [t for t in range(4) if t != RANK]
stalled = range(FIRST, FIRST + COUNT)
for f in stalled:
    print("frame %d: tile %d draw %.1f ms barrier %.1f ms; others barrier %s" % (
        f, RANK, value(f, RANK, "draw_ms"), value(f, RANK, "barrier_ms"),
        " ".join("%.1f" % value(f, t, "barrier_ms") for t in others)))
check(all(value(f, RANK, "draw_ms") >= STALL_MS for f in stalled),
      "the stalled tile's draw time holds the stall in every stalled frame")
check(all(value(f, t, "barrier_ms") >= 0.5 * STALL_MS for f in stalled for t in others),
      "the other tiles wait at least half the stall at the barrier in every stalled frame")
check(all(value(f, RANK, "barrier_ms") < min(value(f, t, "barrier_ms") for t in others) for f in stalled),
      "the stalled tile has the shortest barrier wait of every stalled frame")
unstalled = [f for f in frames if f < FIRST or f >= FIRST + COUNT]
check(all(value(f, RANK, "draw_ms") < STALL_MS for f in unstalled), "no other frame of tile %d is stalled" % RANK)


def slowest_ms(fs):
    return sorted(max(value(f, t, "frame_ms") for t in range(4)) for f in fs)[len(fs) // 2]


before = slowest_ms(range(5, FIRST))
during = slowest_ms(stalled)
after = slowest_ms(range(FIRST + COUNT + 5, 90))
print("median frame time of the slowest tile: before %.1f ms, during %.1f ms, after %.1f ms" % (before, during, after))
check(during >= STALL_MS, "the wall ran at the stalled tile's pace during the stall")
check(after < 0.5 * STALL_MS and after < 3 * before + 10, "after the stall the wall is back to its earlier pace")

summary = read_summary(out)
print(json.dumps(summary["held_back"], indent=1))
check(summary["slowest_tile"] == RANK, "the summary names tile %d as the one that held the wall back most" % RANK)
top = summary["held_back"][0]
check(top["frames_last"] >= COUNT and top["others_waited_ms"] >= COUNT * 0.5 * STALL_MS,
      "it was last at the barrier in at least the %d stalled frames, others waiting >= %.0f ms for it" %
      (COUNT, COUNT * 0.5 * STALL_MS))
text = open(os.path.join(out, "summary.txt")).read()
check("held the wall back     tile 2 (column 0, row 1)" in text, "summary.txt names it with its column and row")
