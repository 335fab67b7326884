"""Stored reference images: tessera-render (headless EGL, Mesa llvmpipe)
draws a few small scenes, and each image is compared with the PNG stored
beside this script in reference/. Every other render test draws its
reference during the test, so a change that alters every path's output at
once (the lighting formula, the normal rule) passes them all; this test is
the one that sees it.

The scenes need nothing outside the repository: the generated plant, a mesh
without normals stored here (reference/box_and_tube.obj: a closed box the
crease rule keeps faceted, an open tube it smooths, whose inside is all back
faces) drawn with back faces culled and drawn, and a dataset that
tessera-build makes of that mesh, drawn with --back-faces auto.

Tolerance: at most 0.1% of an image's pixels (81 of 320x256) may differ by
more than 2 steps of 255 in some channel. llvmpipe is deterministic on one
machine: measured, every image is identical (no pixel differs at all) when
drawn twice, with LP_NUM_THREADS=1 and the default thread count, and from
GCC 12 RelWithDebInfo and Debug builds and a clang 14 Debug build (the
compiler of scripts/sanitize.sh, which runs this test too). The allowance
is for what another CPU or Mesa build may legitimately change: a rounding of
one step in any number of pixels, and a few edge pixels whose coverage falls
the other way (the stitching test measures 0.03-0.05% of them).

What it catches (each tried by hand): the lighting's ambient term 0.25 ->
0.30 (render/gl_common.cpp) moves 54% of the plant's pixels and
20-22% of the mesh images' by more than 2 steps (up to 11); the normal
rule's crease angle 40 -> 10 degrees (the tube drawn faceted) 5.1-7.4% of
the mesh images'; its weights by area alone, without the corner angles,
1.4-2.4%. Each fails it. What it lets pass: ambient 0.25 -> 0.26 moves 60% of
the plant's pixels by 1-3 steps, only 4 of them by 3. The test checks that
it can fail: the fresh image with back faces culled against the reference
with them drawn is far outside the tolerance (4.7% of the pixels).

The renders are forced onto Mesa's software rasterizer (LIBGL_ALWAYS_SOFTWARE,
and glvnd's Mesa vendor file where there is one), whose output the references
are (recorded with Debian 12's Mesa 22.3.6). A different Mesa release may change them beyond the tolerance: then
look at what changed and re-record with scripts/record_references.sh.

  test_reference_images.py --bin DIR --out DIR            compare (the CTest test)
  test_reference_images.py --bin DIR --out DIR --record   print what changed, then overwrite
  test_reference_images.py --bin DIR --out DIR --record --dry-run
"""

import argparse
import glob
import os
import shutil
import struct
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REFERENCE = os.path.join(HERE, "reference")
WALL = os.path.join(REFERENCE, "wall_1x1_320x256.json")
MESH = os.path.join(REFERENCE, "box_and_tube.obj")

# Off by more than 2 steps of 255 (differences are whole steps: 2.5 lies
# between them), on at most this share of the pixels.
THRESHOLD = 2.5 / 255
MAX_SHARE = 0.001
IDIFF = "idiff"

MESH_CAMERA = ["--eye=0.8,-3.2,3.0", "--target=-0.2,0,0.4", "--fov", "40"]


def scenes(dataset):
    """name -> tessera-render arguments (besides --wall and --output)."""
    return {
        "plant": ["--triangles", "20000", "--seed", "1", "--eye=-45,-35,18", "--target=0,0,3"],
        "mesh_back_faces_cull": ["--mesh", MESH, *MESH_CAMERA, "--back-faces", "cull"],
        "mesh_back_faces_draw": ["--mesh", MESH, *MESH_CAMERA, "--back-faces", "draw"],
        "dataset_back_faces_auto": ["--dataset", dataset, *MESH_CAMERA, "--back-faces", "auto"],
    }


def fail(message):
    print("FAIL: " + message, flush=True)
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)
    print("ok: " + message, flush=True)


def software_gl_env():
    env = dict(os.environ, LIBGL_ALWAYS_SOFTWARE="1")
    mesa = sorted(glob.glob("/usr/share/glvnd/egl_vendor.d/*mesa*.json"))
    if mesa:
        env["__EGL_VENDOR_LIBRARY_FILENAMES"] = mesa[0]
    return env


def run(cmd, env):
    print("+ " + " ".join(cmd), flush=True)
    result = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(result.stdout, end="", flush=True)
    # As every GL test: no headless OpenGL 4.5 core context is a skip (CTest
    # skip code 77), not a failure.
    if result.returncode == 1 and "tessera-render: " in result.stdout and " platform: " in result.stdout:
        print("SKIP: tessera-render has no headless OpenGL context here (EGL and Mesa: scripts/setup.sh)", flush=True)
        sys.exit(77)
    return result.returncode


def compare(image, reference):
    """(pixels over THRESHOLD, pixels differing at all, total pixels, max
    difference in steps of 255, where) by idiff. None when idiff cannot
    compare them (a missing file, different sizes)."""
    diff = subprocess.run([IDIFF, "-warn", "0", "-warnpercent", "0", "-fail", str(THRESHOLD), "-failpercent", "0",
                           image, reference], capture_output=True, text=True)
    # idiff prints "N pixels (P%) over T" for each threshold some pixel
    # exceeds, "Max error = E @ (x, y, channel) ...", and PASS when no pixel
    # differs; exit status 0, 1 (warning) or 2 (failure) when it compared,
    # more when it could not.
    if diff.returncode > 2:
        print(diff.stdout + diff.stderr, flush=True)
        return None
    over = {}
    max_steps, where = 0.0, ""
    for line in diff.stdout.splitlines():
        words = line.split()
        if len(words) >= 5 and words[1] == "pixels" and words[3] == "over":
            over[float(words[4])] = int(words[0])
        if line.strip().startswith("Max error"):
            value = line.split("=", 1)[1].split()
            max_steps = float(value[0]) * 255
            where = " ".join(value[1:5]) if len(value) >= 5 else ""
    width, height = image_size(reference)
    # idiff prints the thresholds rounded: match them to within 1e-5.
    count = lambda t: sum(n for printed, n in over.items() if abs(printed - t) < 1e-5)
    return count(THRESHOLD), count(0.0), width * height, max_steps, where


def image_size(path):
    """(width, height) from a PNG's IHDR chunk."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n":
        fail("%s is not a PNG file" % path)
    return struct.unpack(">II", head[16:24])


def describe(figures):
    over, differing, total, max_steps, where = figures
    return ("%d of %d pixels (%.3f%%) off by more than 2/255, %d (%.3f%%) differ at all, max difference %.0f/255 %s"
            % (over, total, 100.0 * over / total, differing, 100.0 * differing / total, max_steps, where)).rstrip()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bin", required=True, help="directory of tessera-render and tessera-build")
    parser.add_argument("--out", required=True, help="directory for the fresh images (emptied first)")
    parser.add_argument("--idiff", default="idiff", help="OpenImageIO's idiff (openimageio-tools)")
    parser.add_argument("--record", action="store_true", help="overwrite the stored references that changed")
    parser.add_argument("--dry-run", action="store_true", help="with --record: print what changed, write nothing")
    args = parser.parse_args()
    global IDIFF
    IDIFF = args.idiff

    env = software_gl_env()
    shutil.rmtree(args.out, ignore_errors=True)
    os.makedirs(args.out)
    dataset = os.path.join(args.out, "box_and_tube.tess")
    check(run([os.path.join(args.bin, "tessera-build"), MESH, "-o", dataset, "--max-triangles-per-leaf", "16"],
              env) == 0, "tessera-build made a dataset of %s" % os.path.basename(MESH))

    fresh = {}
    for name, scene in scenes(dataset).items():
        image = os.path.join(args.out, name + ".png")
        status = run([os.path.join(args.bin, "tessera-render"), "--wall", WALL, *scene, "--output", image], env)
        check(status == 0 and os.path.exists(image) and os.path.getsize(image) > 0, "tessera-render drew %s" % name)
        fresh[name] = image

    if args.record:
        record(fresh, args.dry_run)
        return

    # Every image is compared and its figures printed before the verdict, so
    # that a failure shows which scenes a change moved and how far.
    worst, outside = 0.0, []
    for name, image in fresh.items():
        reference = os.path.join(REFERENCE, name + ".png")
        check(os.path.exists(reference), "%s is stored (scripts/record_references.sh records it)" % reference)
        figures = compare(image, reference)
        check(figures is not None, "idiff compared %s with its reference (same size)" % name)
        print("%s: %s" % (name, describe(figures)), flush=True)
        share = figures[0] / figures[2]
        worst = max(worst, share)
        if share > MAX_SHARE:
            outside.append(name)
    print("worst share of pixels off by more than 2/255: %.3f%% (allowed %.1f%%)" % (100 * worst, 100 * MAX_SHARE))
    check(not outside, "every image matches its stored reference within the tolerance (at most %.1f%% of the pixels "
          "off by more than 2/255)%s" % (100 * MAX_SHARE, "; outside it: " + ", ".join(outside) if outside else ""))
    # The comparison can fail: culling the tube's inside is far outside it.
    wrong = compare(fresh["mesh_back_faces_cull"], os.path.join(REFERENCE, "mesh_back_faces_draw.png"))
    print("mesh_back_faces_cull against the reference drawn with back faces: %s" % describe(wrong), flush=True)
    check(wrong[0] / wrong[2] > 10 * MAX_SHARE, "an image with back faces culled is far outside the tolerance of "
          "the one with them drawn")


def record(fresh, dry_run):
    """Prints, per image, what changed against the stored reference, then
    (unless dry_run) copies the fresh images that differ at all over them;
    identical ones are left alone, so an unchanged image is no change in git."""
    changed = 0
    for name, image in fresh.items():
        reference = os.path.join(REFERENCE, name + ".png")
        if not os.path.exists(reference):
            print("%s: new (no stored reference)" % name)
        else:
            figures = compare(image, reference)
            if figures is None:
                print("%s: cannot be compared with the stored one (another size?)" % name)
            elif figures[1] == 0:
                print("%s: unchanged" % name)
                continue
            else:
                verdict = "outside" if figures[0] / figures[2] > MAX_SHARE else "within"
                print("%s: %s (%s the tolerance)" % (name, describe(figures), verdict))
        changed += 1
        if not dry_run:
            shutil.copyfile(image, reference)
    action = "would overwrite" if dry_run else "overwrote"
    print("%s %d of %d references in %s" % (action, changed, len(fresh), REFERENCE), flush=True)


if __name__ == "__main__":
    main()
