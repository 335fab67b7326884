"""A corrupt payload on a running wall (DESIGN invariant 5): in a copy of a
dataset built from the plant, 8 bytes in the middle of one leaf's level-0
payload in packs/pack_0000.tsp are inverted; the hierarchy is kept, so its
checksum no longer matches. The leaf is the one nearest the first camera, in
full view. 4 headless tile servers draw the copy with --lod off, frustum
culling only and --fetch-wait-ms 1000. Checked:

- a server that wants the leaf logs it once, naming the node, the level, the
  pack file and the payload's byte offset, and never more than once per
  server (it is marked bad and not read again);
- the wall keeps running: every frame of the path arrives from every tile
  and the servers exit cleanly;
- the third frame of the first camera, when everything else is resident
  (stats: at most the bad leaf stalls, on each tile that sees it), equals
  tessera-render --skip-bad-payloads of the copy, which draws the frame
  without that leaf, within the stitching tolerance of test_stitching.py;
- negative control: it differs from the intact dataset's image, so the leaf
  was visible; and that image equals the in-memory plant drawn by
  tessera-render --triangles --seed (the tolerance of
  test_ooc_conservative.py: 8% of pixels differing by a step, 0.1% by more
  than 0.05; measured here: 4.0% and 0.012%), so that the references are not
  checked only against the dataset they come from.

  test_ooc_corrupt.py [gl|embree]   the renderer of the tiles and of the references
With embree the fetch threads that find the bad payload never build its
level's BVH, and the references are tessera-render --renderer embree."""

import os
import re
import shutil
import struct
import subprocess
import sys
from harness import *

renderer = sys.argv[1] if len(sys.argv) > 1 else "gl"

wall = config("wall_2x2_small.json")
orbit = config("paths/plant_orbit.path")
wall_pixels = 640 * 512

out = tmpdir("ooc_corrupt" if renderer == "gl" else "ooc_corrupt_" + renderer)
intact = build_dataset(out, "plant:60000:1", "plant.tess")
corrupt = os.path.join(out, "corrupt.tess")
shutil.copytree(intact, corrupt)

# The camera path: the first orbit camera held for three frames, then three
# more cameras of the orbit (frames fall on keyframe times at 1 Hz).
keys = path_keys(orbit)
held = [keys[0]] * 3 + keys[1:4]
path = os.path.join(out, "path.path")
write_held_path(path, held, "the first camera of plant_orbit.path held, then the orbit")
frames = len(held)
captured = 2
eye = tuple(float(v) for v in keys[0][1:4])

# hierarchy.tsh (docs/dataset_format.md): 80-byte header, 8 bytes per pack,
# then 408-byte node records with their level records from byte 120.
with open(os.path.join(corrupt, "hierarchy.tsh"), "rb") as f:
    data = f.read()
check(data[:4] == b"TSDH", "hierarchy.tsh read")
node_count, pack_count, record_bytes = struct.unpack_from("<III", data, 8)
best = None
for node in range(node_count):
    o = 80 + 8 * pack_count + record_bytes * node
    lo, hi = struct.unpack_from("<3d", data, o), struct.unpack_from("<3d", data, o + 24)
    child_count, level_count = data[o + 80], data[o + 82]
    if child_count != 0 or level_count == 0:
        continue
    triangles, _, pack, _, offset, length = struct.unpack_from("<IIHHQI", data, o + 120)
    if pack != 0:
        continue
    centre = [(a + b) / 2 for a, b in zip(lo, hi)]
    distance = sum((c - e) ** 2 for c, e in zip(centre, eye))
    if best is None or distance < best[0]:
        best = (distance, node, offset, length, triangles)
check(best is not None, "a leaf with its level 0 in pack_0000.tsp")
_, victim, offset, length, triangles = best
pack_path = os.path.join(corrupt, "packs", "pack_0000.tsp")
with open(pack_path, "r+b") as f:
    f.seek(offset + length // 2)
    chunk = f.read(8)
    f.seek(offset + length // 2)
    f.write(bytes(b ^ 0xFF for b in chunk))
print("corrupted node %d level 0 (%d triangles): payload at byte %d, %d bytes; 8 bytes inverted at byte %d" %
      (victim, triangles, offset, length, offset + length // 2))

port = free_port()
log_path = os.path.join(out, "servers.log")
with open(log_path, "w") as log:
    client = start_client(port, wall, out, "--path", path, "--rate", "1", "--capture-frames", str(captured),
                          "--mosaic-every", "0")
    # The held camera is drawn with the settings given, not refined at rest.
    servers = start_servers(port, wall, 4, "--refine-at-rest", "off", "--renderer", renderer, "--dataset", corrupt,
                            "--lod", "off",
                            "--visibility", "frustum",
                            "--fetch-wait-ms", "1000", "--capture-dir", out, log=log)
    check(wait(client, 300, "client") == 0, "client finished: the wall kept answering")
    check(wait(servers, 60, "servers") == 0, "servers exited cleanly")
text = open(log_path).read()
print(text)

summary = read_summary(out)
check(summary["frames_drawn"] == frames and summary["frames_missing_tile"] == 0 and summary["tile_skew"] == 0,
      "all %d frames arrived from every tile" % frames)
lines = [l for l in text.splitlines() if "node %d level 0" % victim in l and "marked bad" in l]
check(1 <= len(lines) <= 4, "the bad payload is logged once per server that wanted it (%d lines)" % len(lines))
for l in lines:
    check("pack_0000.tsp" in l and re.search(r"byte %d\b" % offset, l) is not None and "checksum" in l,
          "the log line names the pack file, the byte offset and the reason")

rows = read_stats(out)
for r in rows:
    print("frame %s tile %s: %s stalls, fetch wait %s ms" % (r["frame"], r["tile"], r["stalls"], r["fetch_wait_ms"]))
seeing = [float(r["frame_ms"]) for r in rows if int(r["stalls"]) > 0]
others = [float(r["frame_ms"]) for r in rows if int(r["stalls"]) == 0]
print("frame time of tiles whose frame wanted the bad leaf: mean %.0f ms over %d frames; others %.0f ms "
      "(--fetch-wait-ms 1000)" % (sum(seeing) / max(1, len(seeing)), len(seeing), sum(others) / max(1, len(others))))
stalls = [int(r["stalls"]) for r in rows if int(r["frame"]) == captured]
check(len(stalls) == 4 and max(stalls) <= 1 and sum(stalls) >= 1,
      "frame %d: the bad leaf is the only level missing (stalls per tile: %s)" % (captured, stalls))


def render(dataset, image, *options):
    cmd = [os.path.join(BIN, "tessera-render"), "--renderer", renderer, "--wall", wall, "--dataset", dataset,
           "--path", path, "--frame", str(captured), "--rate", "1", "--output", image, *options]
    print("+ " + " ".join(cmd), flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True)
    print(r.stdout + r.stderr, end="")
    return r


tiled = os.path.join(out, "wall_seq%06d.png" % (captured + 1))
without = os.path.join(out, "reference_without_node.png")
check(render(corrupt, os.path.join(out, "refused.png")).returncode == 1,
      "tessera-render refuses the corrupt payload by default")
r = render(corrupt, without, "--skip-bad-payloads")
check(r.returncode == 0 and "1 bad payloads left out" in r.stdout, "reference drawn without the bad leaf")
over = differing_pixels(tiled, without)
print("frame %d against the dataset without node %d: %d pixels differ, %d by more than 0.05" %
      (captured, victim, over[0.003], over[0.05]))
check(over[0.003] / wall_pixels <= 0.002 and over[0.05] / wall_pixels <= 0.0002,
      "the frame is drawn without the bad leaf (within the stitching tolerance)")
whole = os.path.join(out, "reference_intact.png")
check(render(intact, whole).returncode == 0, "reference of the intact dataset")
missing = differing_pixels(tiled, whole)
print("frame %d against the intact dataset: %d pixels differ, %d by more than 0.05" %
      (captured, missing[0.003], missing[0.05]))
check(missing[0.05] / wall_pixels > 0.002, "the bad leaf was in view: the intact image differs")
memory = os.path.join(out, "reference_memory.png")
cmd = [os.path.join(BIN, "tessera-render"), "--renderer", renderer, "--wall", wall, "--triangles", "60000", "--seed",
       "1", "--path", path, "--frame", str(captured), "--rate", "1", "--output", memory]
print("+ " + " ".join(cmd), flush=True)
check(subprocess.run(cmd).returncode == 0, "in-memory render of frame %d" % captured)
over = differing_pixels(whole, memory)
check(over[0.003] / wall_pixels <= 0.08 and over[0.05] / wall_pixels <= 0.001,
      "the intact dataset drawn whole equals the in-memory plant (%.2f%% of pixels differ, %.3f%% by more than 0.05)" %
      (100 * over[0.003] / wall_pixels, 100 * over[0.05] / wall_pixels))
