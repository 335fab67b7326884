"""Point datasets on the wall: 4 headless tile servers draw a point dataset
with --lod on --error-px 2 and --fetch-wait-ms large (every frame waits for
the levels it wants), one of scattered data (the generated n-body-like
set, as additive splats and again as blended splats sorted back to front)
and one of surface samples (opaque discs: the generated scan of the
plant). The level of a node is chosen from the whole
wall's pixel density, so, per captured frame:

- the gathered wall (the tiles side by side) equals tessera-render
  --lod-error-px 2 of the whole wall (the same selection, the same splats),
  within the stitching tolerance of test_stitching.py, and so do the strips
  8 pixels wide across the seams, where discs straddle two tiles;
- every tile drew exactly the points the reference's selection gives for
  its sub-frustum (stats.csv), and all four drew the same camera;
- levels of detail drew fewer points than the finest levels of the same
  tiles (a chain of clusterings was used at all; measured 85% on the
  clustered set and less on the scan at 2 px on this 640x512 wall).

Negative controls: the wall against the reference of the finest levels
(LOD changes the image), and against another frame's reference. The camera
path is the orbit tessera-render fits to each dataset's bounds."""

import os
import re
import subprocess
from harness import *

wall = config("wall_2x2_small.json")
rate = 1.0
frames = [0, 3]
wall_w, wall_h = 640, 512
error_px = "2"

out = tmpdir("points_wall")


def build_points(source, name):
    dataset = os.path.join(out, name)
    cmd = [os.path.join(BIN, "tessera-build"), source, "-o", dataset, "--leaf-points", "2048"]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode == 0, "point dataset built from " + source)
    return dataset


def render(dataset, path, k, image, *options):
    """The reference; returns tile -> (points with LOD, points at the finest level)."""
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, "--dataset", dataset, "--path", path,
           "--frame", str(k), "--rate", str(rate), "--output", image, *splat_options, *options]
    print("+ " + " ".join(cmd), flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True)
    print(r.stdout + r.stderr, end="")
    check(r.returncode == 0, "reference render " + os.path.basename(image))
    tiles = {}
    for m in re.finditer(r"tile (\d+) at pixel \d+,\d+ \(\d+x\d+\): (\d+) points in \d+ node levels with LOD, "
                         r"(\d+) at the finest level", r.stdout):
        tiles[int(m.group(1))] = (int(m.group(2)), int(m.group(3)))
    return tiles


def strips(image, name):
    return seam_strips(image, name, out, wall_w, wall_h)


within = within_stitching


built = {}
for source, name, splats in (("points:clustered:60000:1", "clustered", "additive"),
                             ("points:clustered:60000:1", "clustered_blended", "blended"),
                             ("points:scanned:60000:1", "scanned", "opaque")):
    splat_options = ["--splats", splats] if splats == "blended" else []
    if source not in built:
        built[source] = build_points(source, name + ".tess")
    dataset = built[source]
    path = os.path.join(out, name + "_orbit.path")
    cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, "--dataset", dataset, "--write-path", path]
    check(subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode == 0, "the orbit fitted to " + name)
    run = os.path.join(out, name)
    os.makedirs(run)
    port = free_port()
    log_path = os.path.join(run, "servers.log")
    with open(log_path, "w") as log:
        client = start_client(port, wall, run, "--path", path, "--rate", str(rate), "--frames", str(frames[-1] + 1),
                              "--capture-frames", ",".join(map(str, frames)), "--mosaic-every", "0")
        servers = start_servers(port, wall, 4, "--dataset", dataset, "--lod", "on", "--error-px", error_px,
                                "--fetch-wait-ms", "60000", "--capture-dir", run, *splat_options, log=log)
        check(wait(client, 300, "client") == 0, name + ": client finished")
        check(wait(servers, 60, "servers") == 0, name + ": servers exited")
    text = open(log_path).read()
    print(text)
    check("splats " + splats in text, name + ": the servers draw %s splats" % splats)
    check("levels of detail on" in text, name + ": with levels of detail")
    rows = read_stats(run)
    check(not skewed_frames(rows, 4), name + ": every frame drawn by all four tiles for one camera")
    stats = {(int(r["frame"]), int(r["tile"])): r for r in rows}
    lod_total = finest_total = 0
    for k in frames:
        tiled = os.path.join(run, "wall_seq%06d.png" % (k + 1))
        check(os.path.exists(tiled), name + ": gathered wall image of frame %d" % k)
        ref = os.path.join(run, "reference_lod_%d.png" % k)
        tiles = render(dataset, path, k, ref, "--lod-error-px", error_px)
        check(sorted(tiles) == [0, 1, 2, 3], name + ": the reference reports each tile's points")
        check(within(tiled, ref, wall_w * wall_h, 0, "%s frame %d" % (name, k)),
              name + ": frame %d, the wall is the whole-wall reference" % k)
        for (seam, a, pixels), (_, b, _) in zip(strips(tiled, "%s_%d" % (name, k)), strips(ref, "%s_ref_%d" % (name, k))):
            check(within(a, b, pixels, 2, "%s frame %d %s seam" % (name, k, seam)),
                  name + ": frame %d, %s seam strip" % (k, seam))
        for t in range(4):
            drawn, finest = tiles[t]
            row = stats[(k, t)]
            check(int(row["stalls"]) == 0, name + ": frame %d tile %d drew every level it wanted" % (k, t))
            check(int(row["triangles"]) == drawn,
                  name + ": frame %d tile %d drew the reference's %d points (stats: %s)" % (k, t, drawn, row["triangles"]))
            lod_total += drawn
            finest_total += finest
        # Negative controls: the finest levels' image, another frame's.
        finest_ref = os.path.join(run, "reference_finest_%d.png" % k)
        render(dataset, path, k, finest_ref)
        check(not within(tiled, finest_ref, wall_w * wall_h, 0, "%s frame %d against the finest" % (name, k)),
              name + ": frame %d, the finest levels are another image (LOD changed it)" % k)
    other = os.path.join(run, "reference_other.png")
    render(dataset, path, frames[-1] + 5, other, "--lod-error-px", error_px)
    check(not within(os.path.join(run, "wall_seq%06d.png" % (frames[0] + 1)), other, wall_w * wall_h, 0,
                     name + " against another frame"), name + ": another camera's reference fails the comparison")
    print("%s: LOD drew %d points, the finest levels of the same tiles %d (%.0f%%)" %
          (name, lod_total, finest_total, 100.0 * lod_total / max(finest_total, 1)))
    check(lod_total < 0.95 * finest_total, name + ": levels of detail drew fewer points than the finest levels")
print("ok: test_points_wall")
