"""Out-of-core accuracy of approximate visibility (PLP, iWalk seeds/000 ch.
4.2-4.3.1): 4 headless tile servers draw a dataset built from the plant with
--visibility approximate and a triangle budget per tile and frame, every
leaf at level 0 (--lod off), and --fetch-wait-ms large so that every frame
has the geometry its front chose. PLP promises no image, so the test reports
its accuracy: the share of correct pixels of each captured wall image against
the dataset drawn whole at level 0 by tessera-render --dataset (the same
geometry, so only visibility can differ); that reference is itself checked
against the in-memory plant (tessera-render --triangles --seed, the input),
with the tolerance test_ooc_conservative.py states for these frames (8% of
pixels differing by a step, 0.1% by more than 0.05; measured here: 4.0-4.5%
and 0.010-0.015%), so that a dataset is never checked only against another
dataset. A pixel is correct when no channel differs by more than 0.05 (12
of 255 steps; edges rasterized a little differently by the tiles stay
correct, see test_stitching.py).

The budget, 20000 triangles, is about two thirds of the 27-30 k triangles a
tile's frustum holds along this exterior orbit, where most of the plant is in
view and little is hidden. iWalk reported a median of 98% correct pixels.
Measured here: 98.0%, 99.3% and 99.2% on frames 0, 4 and 9 (median 99.2%).
Checked: every frame at least 94% and the median at least 97%. Negative
controls, run with the same budget (tessera-server --inject-weak-front, a
testing aid): the front as iWalk's PLP first filled it, in mean ray
contribution order and stopped at the first node over the budget (measured
here: 95.8%, 98.2% and 92.6%), and a front in node order (no priority
rays; measured: 93.1%, 75.9% and 78.0%), must both fail these bounds.
The same frames with no budget must be correct (100% within the stitching
tolerance) and the budget must have cut triangles, or the figure means
nothing."""

import os
import statistics
import subprocess
from harness import *

wall = config("wall_2x2_small.json")
path = config("paths/plant_orbit.path")
rate = 1.0
frames = [0, 4, 9]
budget = 20000
wall_pixels = 640 * 512

out = tmpdir("ooc_approximate")
dataset = build_dataset(out, "plant:60000:1", "plant.tess")


def run_wall(name, *options):
    run_out = os.path.join(out, name)
    os.makedirs(run_out)
    port = free_port()
    log_path = os.path.join(run_out, "servers.log")
    with open(log_path, "w") as log:
        client = start_client(port, wall, run_out, "--path", path, "--rate", str(rate), "--frames",
                              str(frames[-1] + 1), "--capture-frames", ",".join(map(str, frames)),
                              "--mosaic-every", "0")
        servers = start_servers(port, wall, 4, "--dataset", dataset, "--lod", "off", "--fetch-wait-ms", "60000",
                                "--capture-dir", run_out, *options, log=log)
        check(wait(client, 300, "client") == 0, name + ": client finished")
        check(wait(servers, 60, "servers") == 0, name + ": servers exited")
    print(open(log_path).read())
    rows = read_stats(run_out)
    per_frame = {}
    for r in rows:
        f = per_frame.setdefault(int(r["frame"]), {"triangles": 0, "stalls": 0})
        f["triangles"] += int(r["triangles"])
        f["stalls"] += int(r["stalls"])
    return run_out, per_frame


def reference(k, *source):
    image = os.path.join(out, "reference_%s_%d.png" % ("dataset" if "--dataset" in source else "memory", k))
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, *source, "--path", path, "--frame", str(k),
           "--rate", str(rate), "--output", image]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd).returncode == 0, "reference render of frame %d" % k)
    return image


def shares_of(name, run_out, runs, refs):
    """The share of correct pixels of each captured frame of `run_out` against `refs`."""
    shares = []
    for k in frames:
        over = differing_pixels(os.path.join(run_out, "wall_seq%06d.png" % (k + 1)), refs[k])
        correct = 1.0 - over[0.05] / wall_pixels
        shares.append(correct)
        print("%s, frame %d: budget %d per tile: %d triangles drawn over the tiles, %.2f%% of pixels correct "
              "(%.2f%% within one step)" % (name, k, budget, runs[k]["triangles"], 100 * correct,
                                            100 * (1.0 - over[0.003] / wall_pixels)))
    return shares


def passes(shares):
    return min(shares) >= 0.94 and statistics.median(shares) >= 0.97


approx_out, approx = run_wall("approximate", "--visibility", "approximate", "--triangle-budget", str(budget))
full_out, full = run_wall("unbudgeted", "--visibility", "approximate")

refs = {}
for k in frames:
    check(approx[k]["stalls"] == 0 and full[k]["stalls"] == 0, "frame %d: every tile drew what it chose" % k)
    refs[k] = reference(k, "--dataset", dataset)
    memory = differing_pixels(refs[k], reference(k, "--triangles", "60000", "--seed", "1"))
    check(memory[0.003] / wall_pixels <= 0.08 and memory[0.05] / wall_pixels <= 0.001,
          "frame %d: the dataset drawn whole equals the in-memory plant (%.2f%% of pixels differ, %.3f%% by more "
          "than 0.05)" % (k, 100 * memory[0.003] / wall_pixels, 100 * memory[0.05] / wall_pixels))
    over = differing_pixels(os.path.join(full_out, "wall_seq%06d.png" % (k + 1)), refs[k])
    check(over[0.003] / wall_pixels <= 0.002 and over[0.05] / wall_pixels <= 0.0002,
          "frame %d without a budget equals the dataset drawn whole" % k)
    check(approx[k]["triangles"] < full[k]["triangles"],
          "frame %d: the budget cut the triangles drawn (%d, %d without a budget)" %
          (k, approx[k]["triangles"], full[k]["triangles"]))

shares = shares_of("approximate", approx_out, approx, refs)
for k, correct in zip(frames, shares):
    check(correct >= 0.94, "frame %d: at least 94%% of pixels correct (%.2f%%)" % (k, 100 * correct))
median = statistics.median(shares)
print("approximate visibility, budget %d triangles per tile: median %.2f%% correct pixels (iWalk: 98%%)" %
      (budget, 100 * median))
check(median >= 0.97, "median share of correct pixels at least 97%")
check(passes(shares), "the front passes the bounds")

# Negative controls: worse fronts under the same budget fail the same bounds.
for weak, what in (("stop", "stopped at the first node over the budget"), ("node-order", "in node order")):
    weak_out, weak_runs = run_wall("weak_" + weak, "--visibility", "approximate", "--triangle-budget", str(budget),
                                   "--inject-weak-front", weak)
    check(all(weak_runs[k]["stalls"] == 0 for k in frames), "%s front: every tile drew what it chose" % weak)
    weak_shares = shares_of("front " + what, weak_out, weak_runs, refs)
    print("front %s: %s correct pixels, median %.2f%%" %
          (what, ", ".join("%.2f%%" % (100 * x) for x in weak_shares), 100 * statistics.median(weak_shares)))
    check(not passes(weak_shares), "a front %s fails the bounds (some frame under 94%% or the median under 97%%)" %
          what)
