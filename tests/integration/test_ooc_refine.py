"""Refinement while the camera rests (seeds/002 sec. 4): the wall draws a
resting camera again with the exact image's settings until every tile's image
is exact, and a camera that moves ends it at once.

4 headless tile servers draw a dataset of the plant with settings far from
exact while the camera moves (--lod on --error-px 8, approximate visibility
with 20000 triangles a tile), along a path of five cameras played in
lockstep: keys 0, 1, 1, 1, 2 of plant_orbit.path, so that cameras 3 and 4 do
not move (a client that keeps sending a camera that rests), then camera 5
moves and rests at the end, where the client waits for the exact image
(--rest-s). Cameras 2, 4 and 5 are captured, and the exact image the wall
refines camera 5 to (wall_seq000005_exact.png).

- The rows of cameras 3 and 4 are frames drawn at rest, camera 4's exact on
  every tile; camera 5's first frame is drawn as a moving one (refine
  "moving", lod_px 8 on every tile): the move ended the rest.
- The exact images (camera 4's capture, camera 5's _exact) equal the dataset
  drawn whole by tessera-render --dataset within the stitching tolerance of
  test_ooc_late.py (0.2% of pixels differing by a step, 0.02% by more than
  0.05), and the moving captures (cameras 2 and 5) are outside it: the
  comparison sees the moving settings.
- The summary counts the frames drawn for moving cameras apart from those
  drawn at rest, and reports the time from the last camera to the exact
  image.
- --refine-at-rest off (negative control): every frame is a moving one,
  camera 4's capture is outside the tolerance, no exact image comes and none
  is written.
- --target-fps along eight cameras of the orbit, one per frame, then a rest:
  every tile draws each frame with the same LOD threshold (seams agree); a
  target no wall reaches (1000 fps) makes it coarser frame after frame, one
  every wall beats (2 fps) finer; the rest still ends in the exact image,
  which equals the dataset drawn whole, and the summary reports its time.

With the argument "embree" the tiles are ray-traced (--renderer embree),
approximate visibility is PLP without image-space tests and the references
are tessera-render --renderer embree --dataset; the first run only (the frame
loop's part is the same for both renderers)."""

import os
import subprocess
import sys
from harness import *

renderer = ["--renderer", "embree"] if sys.argv[1:] == ["embree"] else []

wall = config("wall_2x2_small.json")
orbit = config("paths/plant_orbit.path")
wall_pixels = 640 * 512

out = tmpdir("ooc_refine" + ("_embree" if renderer else ""))
dataset = build_dataset(out, "plant:60000:1", "plant.tess")
keys = path_keys(orbit)
path = os.path.join(out, "stops.path")
write_held_path(path, [keys[0], keys[3], keys[3], keys[3], keys[6]],
                "keys 0, 3, 3, 3, 6 of plant_orbit.path: the camera stops at frames 2 and 3")
moving = ["--dataset", dataset, "--lod", "on", "--error-px", "8", "--visibility", "approximate",
          "--triangle-budget", "20000", "--prefetch", "off", *renderer]


def run(name, rest_s, *extra, camera_path=path, captured="1,3,4"):
    run_out = os.path.join(out, name)
    os.makedirs(run_out)
    port = free_port()
    with open(os.path.join(run_out, "servers.log"), "w") as log:
        client = start_client(port, wall, run_out, "--path", camera_path, "--rate", "1", "--capture-frames", captured,
                              "--mosaic-every", "0", "--rest-s", str(rest_s))
        servers = start_servers(port, wall, 4, *moving, *extra, "--capture-dir", run_out, log=log)
        check(wait(client, 300, "client") == 0, "%s: client finished" % name)
        check(wait(servers, 60, "servers") == 0, "%s: servers exited" % name)
    rows = read_stats(run_out, rest=True)
    by_seq = {}
    for r in rows:
        by_seq.setdefault(int(r["seq"]), []).append(r)
    for seq in sorted(by_seq):
        print("%s camera %d: %s" % (name, seq, ", ".join(
            "tile %s frame %s %s lod %s stalls %s" % (r["tile"], r["frame"], r["refine"], r["lod_px"], r["stalls"])
            for r in by_seq[seq])))
    return run_out, by_seq, read_summary(run_out)


def reference(k, camera_path=path):
    image = os.path.join(out, "reference_%s_%d.png" % (os.path.basename(camera_path), k))
    if not os.path.exists(image):
        cmd = [os.path.join(BIN, "tessera-render"), "--wall", wall, "--dataset", dataset, "--path", camera_path,
               "--frame", str(k), "--rate", "1", "--output", image, *renderer]
        print("+ " + " ".join(cmd), flush=True)
        check(subprocess.run(cmd).returncode == 0, "reference render of frame %d" % k)
    return image


def within_tolerance(image, k, camera_path=path):
    over = differing_pixels(image, reference(k, camera_path))
    any_share, big_share = over[0.003] / wall_pixels, over[0.05] / wall_pixels
    print("%s: %.4f%% of pixels differ from the dataset drawn whole, %.4f%% by more than 0.05" %
          (os.path.relpath(image, out), 100 * any_share, 100 * big_share))
    return any_share <= 0.002 and big_share <= 0.0002


def first_frame(rows):
    first = min(int(r["frame"]) for r in rows)
    return [r for r in rows if int(r["frame"]) == first]


run_out, by_seq, summary = run("refine", 60)
check(all(r["refine"] in ("refining", "rest-exact") for seq in (3, 4) for r in by_seq[seq]),
      "cameras 3 and 4, which did not move, are drawn at rest")
check(sorted(r["refine"] for r in by_seq[4]) == ["rest-exact"] * 4, "camera 4 is exact on every tile")
check([r["refine"] for r in first_frame(by_seq[2])] == ["moving"] * 4 and
      all(float(r["lod_px"]) == 8 for r in first_frame(by_seq[2])), "camera 2 is drawn with the moving settings")
fifth = first_frame(by_seq[5])
check(len(fifth) == 4 and all(r["refine"] == "moving" and float(r["lod_px"]) == 8 for r in fifth),
      "camera 5 moved: its first frame is a moving one on every tile, LOD at 8 px again")
check(any(r["refine"] == "rest-exact" for r in by_seq[5]), "camera 5 refined to an exact image at rest")
check(all(float(r["lod_px"]) == 0 for seq in (3, 4) for r in by_seq[seq]), "frames at rest draw the finest levels")
check(within_tolerance(os.path.join(run_out, "wall_seq000004.png"), 3),
      "camera 4 (at rest) equals the dataset drawn whole")
check(within_tolerance(os.path.join(run_out, "wall_seq000005_exact.png"), 4),
      "the exact image of camera 5 equals the dataset drawn whole")
check(not within_tolerance(os.path.join(run_out, "wall_seq000002.png"), 1) and
      not within_tolerance(os.path.join(run_out, "wall_seq000005.png"), 4),
      "the moving captures are outside the tolerance (the comparison sees the moving settings)")
check(summary["frames_drawn"] == 3 and summary["rest_frames"] >= 3 and summary["cameras_sent"] == 5,
      "summary: 3 frames for moving cameras, %d at rest" % summary["rest_frames"])
rests = summary["rests"]
check(len(rests) == 1 and rests[0]["frame"] == 4 and rests[0]["seq"] == 5 and rests[0]["exact_after_s"] is not None
      and 0 < rests[0]["exact_after_s"] < 60,
      "summary: one rest, after frame 4, the exact image %.2f s after its camera" % (rests[0]["exact_after_s"] or -1))
text = open(os.path.join(run_out, "summary.txt")).read()
check("the exact image" in text and "at rest" in text, "summary.txt reports the rest")

if renderer:
    print("PASSED")
    sys.exit(0)

off_out, off_seq, off_summary = run("off", 3, "--refine-at-rest", "off")
check(all(r["refine"] == "moving" for rows in off_seq.values() for r in rows), "off: every frame is a moving one")
check(off_summary["frames_drawn"] == 5 and off_summary["rest_frames"] == 0, "off: 5 frames, none at rest")
check([r["exact_after_s"] for r in off_summary["rests"]] == [None], "off: no exact image")
check(not os.path.exists(os.path.join(off_out, "wall_seq000005_exact.png")), "off: no exact image written")
check(not within_tolerance(os.path.join(off_out, "wall_seq000004.png"), 3),
      "off: camera 4 keeps the moving settings' image")
# A frame-rate target along eight cameras that move, one per frame.
walk = os.path.join(out, "walk.path")
write_held_path(walk, keys[:8], "keys 0..7 of plant_orbit.path, one per frame")


def thresholds(by_seq):
    """Per moving camera, the LOD threshold its first frame was drawn with, which every tile must share."""
    chosen = []
    for seq in sorted(by_seq):
        first = first_frame(by_seq[seq])
        check(len({r["lod_px"] for r in first}) == 1, "camera %d: every tile drew the same LOD threshold" % seq)
        chosen.append(float(first[0]["lod_px"]))
    return chosen


fast_out, fast_seq, fast_summary = run("target_1000", 60, "--target-fps", "1000", camera_path=walk, captured="7")
rising = thresholds(fast_seq)
print("1000 fps: thresholds %s" % rising)
check(rising[0] == 8 and all(b > a for a, b in zip(rising, rising[1:])),
      "a target no wall reaches makes every frame coarser than the last")
check(any(r["refine"] == "rest-exact" for r in fast_seq[8]) and
      within_tolerance(os.path.join(fast_out, "wall_seq000008_exact.png"), 7, walk),
      "after the path the rest still ends in the exact image")
check(fast_summary["rests"][0]["exact_after_s"] is not None and
      abs(fast_summary["lod_px_max"] - rising[-1]) <= 0.001 * rising[-1],
      "the summary reports the rest's time and the thresholds chosen")
slow_out, slow_seq, slow_summary = run("target_2", 0, "--target-fps", "2", camera_path=walk, captured="7")
falling = thresholds(slow_seq)
print("2 fps: thresholds %s" % falling)
check(falling[0] == 8 and all(b < a for a, b in zip(falling[:5], falling[1:5])),
      "a target every wall beats makes the frames finer")
print("PASSED")
