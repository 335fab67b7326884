"""Out of core for real (DESIGN invariant 4): 4 headless tile servers with
--cache-mb 24 --gpu-mb 8 fly through a plant of 4 M triangles whose finest
levels alone decode to about 120 MiB (all levels about twice that), several
times the 32 MiB a server may keep, and must stay within their budgets.

Each server prints "peak resident memory X MiB" (getrusage ru_maxrss) when it
exits. The same servers first draw a tiny dataset along the same path: their
peak there is the constant (GL context and driver, libraries, framebuffer,
threads; llvmpipe's arena is host memory it zeroes when created, so the
constant holds the 8 MiB arena already). Checked per tile:

  peak <= constant + cache + arena + slack, slack = 48 MiB,

(with embree, test_ooc_memory.py embree: the tiles ray-traced, --cache-mb 32
and no arena, the cache holding the levels' BVHs in the same 32 MiB; margins
measured 11.7-12.6 MiB, the BVH builds' temporaries included; slack 24 MiB)

the slack covering what grows with the frame rather than with the dataset
(llvmpipe bins the 240 k triangles a tile draws here before it rasterizes),
the fetch threads' read and decode buffers, the upload staging copy, and the
heap's high-water mark (glibc keeps what was freed: M_TRIM_THRESHOLD). It is
derived from the margin, peak - (constant + cache + arena), measured here
over 6 runs: 33-38 MiB on tiles 0 and 1, 19-23 MiB on tiles 2 and 3, each
tile's the same within 4 MiB from run to run; 48 MiB is the largest margin
and a third. A cache that kept twice its budget without saying so adds
about 24 MiB and fails tiles 0 and 1 (tried by hand, a cache that charged
half of what it holds: margins 53-60 MiB there); the finest levels are 2.5
times the slack, so a cache that kept them would fail every tile. The old
slack, 64 MiB over a 1 M-triangle plant whose finest levels decoded to
31 MiB, passed that cache (its largest margin 40.5 MiB).
The statistics check the budget tightly: the resident
geometry a server reports (CPU cache + GPU arena in use) never exceeds
cache + arena in any frame, while each tile reads more than its cache from
disk over the path (stored bytes, which decode to several times as many:
levels were evicted and read again). The tiles stall in most frames (they
never wait for a level: --fetch-wait-ms 0 by default); that does not matter
here."""

import os
import re
import subprocess
import sys
from harness import *

renderer = sys.argv[1] if len(sys.argv) > 1 else "gl"

wall = config("wall_2x2_small.json")
path = config("paths/plant_flythrough.path")
cache_mb, gpu_mb, slack_mb = 24, 8, 48
frames = 40
budget_options = ["--cache-mb", str(cache_mb), "--gpu-mb", str(gpu_mb)]
if renderer == "embree":
    # No arena: the cache holds the levels' BVHs in the same 32 MiB.
    # Slack: twice the margins measured (no llvmpipe bins here), so that a
    # cache keeping twice its budget (32 MiB more) fails.
    cache_mb, gpu_mb, slack_mb = cache_mb + gpu_mb, 0, 24
    budget_options = ["--renderer", "embree", "--cache-mb", str(cache_mb)]

out = tmpdir("ooc_memory" if renderer == "gl" else "ooc_memory_" + renderer)


def build(source, name, *options):
    dataset = os.path.join(out, name)
    cmd = [os.path.join(BIN, "tessera-build"), source, "-o", dataset, "--memory", "512M", *options]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode == 0, "dataset built from " + source)
    return dataset


def run_wall(name, dataset):
    run_out = os.path.join(out, name)
    os.makedirs(run_out)
    port = free_port()
    log_path = os.path.join(run_out, "servers.log")
    with open(log_path, "w") as log:
        client = start_client(port, wall, run_out, "--path", path, "--rate", "2", "--frames", str(frames),
                              "--mosaic-every", "0")
        servers = start_servers(port, wall, 4, "--dataset", dataset, *budget_options, log=log)
        check(wait(client, 300, "client") == 0, name + ": client finished")
        check(wait(servers, 60, "servers") == 0, name + ": servers exited")
    text = open(log_path).read()
    print(text)
    peaks = {int(t): float(mib) for t, mib in
             re.findall(r"\[tile (\d+)\] exiting after \d+ frames.*peak resident memory ([0-9.]+) MiB", text)}
    check(sorted(peaks) == [0, 1, 2, 3], name + ": every tile reported its peak resident memory")
    summary = read_summary(run_out)
    check(summary["frames_drawn"] == frames and summary["tile_skew"] == 0, name + ": all %d frames drawn" % frames)
    print("%s: %d of %d frames had a stall" % (name, summary["stall_frames"], frames))
    return text, peaks, read_stats(run_out)


tiny = build("plant:2000:1", "tiny.tess")
# The same dataset for both renderers' runs of this test: built once.
big = shared_dataset("plant:4000000:1", "plant_4m", "--memory", "512M", "--max-triangles-per-leaf", "8192")
_, constant, _ = run_wall("tiny", tiny)
text, peaks, rows = run_wall("plant", big)

decoded = re.search(r"the finest levels \((\d+) triangles, ([0-9.]+) MiB (?:decoded|as ray-traced scenes at most)\)",
                    text)
check(decoded is not None, "the servers state the size of the finest levels")
decoded_mib = float(decoded.group(2))
print("finest levels: %s triangles, %.0f MiB decoded; budgets: cache %d MiB + arena %d MiB" %
      (decoded.group(1), decoded_mib, cache_mb, gpu_mb))
check(decoded_mib >= 1.8 * (cache_mb + gpu_mb), "the finest levels alone are far larger than the budgets")
check(decoded_mib >= 2 * slack_mb, "the finest levels are more than twice the slack: a cache that kept them fails")
check("levels of detail on" in text, "the servers turned levels of detail on (the dataset does not fit)")

budget = (cache_mb + gpu_mb) << 20
for t in range(4):
    mine = [r for r in rows if int(r["tile"]) == t]
    resident = max(int(r["resident_bytes"]) for r in mine)
    read = sum(int(r["bytes_demand"]) + int(r["bytes_prefetch"]) for r in mine)
    limit = constant[t] + cache_mb + gpu_mb + slack_mb
    print("tile %d: peak %.1f MiB, constant %.1f MiB, margin over constant + cache + arena %.1f MiB (slack %d), "
          "limit %.1f MiB; resident geometry at most %.1f MiB; %.1f MiB read from disk" %
          (t, peaks[t], constant[t], peaks[t] - constant[t] - cache_mb - gpu_mb, slack_mb, limit, resident / 2**20,
           read / 2**20))
    check(resident <= budget, "tile %d: resident geometry never exceeded cache + arena" % t)
    if renderer == "gl":
        check(read > (cache_mb << 20), "tile %d: read more than its cache from disk (levels were evicted)" % t)
    else:
        # A level's scene is charged 70-78 bytes a triangle, its payload is
        # about 4 bytes a triangle on disk: what a quarter of the cache's
        # size in payloads builds is more than the cache holds.
        check(read > (cache_mb << 20) // 4,
              "tile %d: read more than a quarter of its cache from disk, whose scenes are more than it holds (levels "
              "were evicted)" % t)
    check(peaks[t] <= limit, "tile %d: peak resident memory within constant + cache + arena + %d MiB" % (t, slack_mb))
