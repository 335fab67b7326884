"""Out of core for real (DESIGN invariant 4): 4 headless tile servers with
--cache-mb 8 --gpu-mb 8 fly through a plant of 1 M triangles whose finest
levels alone decode to about 31 MiB (all levels about twice that), several
times the 16 MiB a server may keep, and must stay within their budgets.

Each server prints "peak resident memory X MiB" (getrusage ru_maxrss) when it
exits. The same servers first draw a tiny dataset along the same path: their
peak there is the constant (GL context and driver, libraries, framebuffer,
threads; llvmpipe's arena is host memory it zeroes when created, so the
constant holds the 8 MiB arena already). Checked per tile:

  peak <= constant + cache + arena + slack, slack = 64 MiB,

the slack covering what grows with the triangles a frame draws rather than
with the dataset (llvmpipe bins every triangle of a frame before it
rasterizes; about 130 k triangles per tile here), the fetch threads' read and
decode buffers, the upload staging copy and allocator fragmentation.
Measured here: constant 217-223 MiB, peaks 247-282 MiB, so 10-45 MiB above
constant + budgets. The statistics check the budget tightly: the resident
geometry a server reports (CPU cache + GPU arena in use) never exceeds
cache + arena in any frame, while each tile reads more than its budgets from
disk over the path (levels were evicted and read again)."""

import os
import re
import subprocess
from harness import *

wall = config("wall_2x2_small.json")
path = config("paths/plant_flythrough.path")
cache_mb, gpu_mb, slack_mb = 8, 8, 64
frames = 40

out = tmpdir("ooc_memory")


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
        servers = start_servers(port, wall, 4, "--dataset", dataset, "--cache-mb", str(cache_mb), "--gpu-mb",
                                str(gpu_mb), log=log)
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
big = build("plant:1000000:1", "plant.tess", "--max-triangles-per-leaf", "8192")
_, constant, _ = run_wall("tiny", tiny)
text, peaks, rows = run_wall("plant", big)

decoded = re.search(r"the finest levels \((\d+) triangles, ([0-9.]+) MiB decoded\)", text)
check(decoded is not None, "the servers state the decoded size of the finest levels")
decoded_mib = float(decoded.group(2))
print("finest levels: %s triangles, %.0f MiB decoded; budgets: cache %d MiB + arena %d MiB" %
      (decoded.group(1), decoded_mib, cache_mb, gpu_mb))
check(decoded_mib >= 1.8 * (cache_mb + gpu_mb), "the finest levels alone are far larger than the budgets")
check("levels of detail on" in text, "the servers turned levels of detail on (the dataset does not fit)")

budget = (cache_mb + gpu_mb) << 20
for t in range(4):
    mine = [r for r in rows if int(r["tile"]) == t]
    resident = max(int(r["resident_bytes"]) for r in mine)
    read = sum(int(r["bytes_demand"]) + int(r["bytes_prefetch"]) for r in mine)
    limit = constant[t] + cache_mb + gpu_mb + slack_mb
    print("tile %d: peak %.1f MiB, constant %.1f MiB, peak - constant %.1f MiB, limit %.1f MiB; resident geometry "
          "at most %.1f MiB; %.1f MiB read from disk" % (t, peaks[t], constant[t], peaks[t] - constant[t], limit,
                                                         resident / 2**20, read / 2**20))
    check(resident <= budget, "tile %d: resident geometry never exceeded cache + arena" % t)
    check(read > (cache_mb << 20), "tile %d: read more than its cache from disk (levels were evicted)" % t)
    check(peaks[t] <= limit, "tile %d: peak resident memory within constant + cache + arena + %d MiB" % (t, slack_mb))
