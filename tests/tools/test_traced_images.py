"""One picture, two renderers (invariant 8): tessera-render --renderer embree
(ray-traced on the CPU) against --renderer gl (llvmpipe through headless EGL)
of the same scene, camera and frame: the whole 2x2 wall of the 20k-triangle
plant on the orbit (outside) and on the fly-through (inside, among the pipe
racks), one tile of it, and a mesh with vertex colours (the reference mesh
box_and_tube.obj with a colour per vertex from its position, written here)
with back faces drawn (the tube's inside shows) and measured (auto); and out
of core, datasets tessera-build makes of these (the plant's fly-through at
every leaf's level 0 and with levels of detail at 2 px, the coloured mesh),
drawn by the node tracer (one BVH a level) against the node renderer, and
the Stanford bunny of ../shared/data/models as a dataset when it is there.

Tolerance, the ray tracer's own: at most 0.5% of an image's pixels may
differ by more than 0.05 in some channel. Where they differ and why: on
triangle edges, where GL's rasterization rule (coverage of the pixel centre
in fixed-point window coordinates) and the ray through that centre can pick
different triangles, and where two surfaces lie within depth rounding of
each other. Measured (figures below, printed by each run): 0.011% of the
plant's pixels on the orbit, the others below 0.1%.

It can fail: the ray-traced orbit frame 3 against GL's frame 4 (1/30 s later)
differs in about 11% of the pixels, far outside the tolerance.

  test_traced_images.py --bin DIR --out DIR [--idiff IDIFF] --source DIR
"""

import argparse
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import test_reference_images as common  # noqa: E402  (software GL, running tessera-render, checks)

MAX_SHARE = 0.005  # of the pixels
THRESHOLD = 0.05


def coloured_mesh(path):
    """box_and_tube.obj with a vertex colour from each vertex's position."""
    with open(common.MESH) as f, open(path, "w") as out:
        out.write("# box_and_tube.obj with vertex colours (tests/tools/test_traced_images.py)\n")
        for line in f:
            words = line.split()
            if words and words[0] == "v":
                x, y, z = (float(w) for w in words[1:4])
                r, g, b = (min(1.0, max(0.0, c)) for c in (0.5 + 0.3 * x, 0.5 + 0.4 * y, 0.2 + 0.5 * z))
                out.write("v %s %s %s %.4f %.4f %.4f\n" % (words[1], words[2], words[3], r, g, b))
            elif not line.startswith("#"):
                out.write(line)


def scenes(source, mesh, datasets):
    """name -> (wall, tessera-render arguments besides --wall, --renderer and --output)."""
    wall = os.path.join(source, "config", "wall_2x2_small.json")
    orbit = os.path.join(source, "config", "paths", "plant_orbit.path")
    walk = os.path.join(source, "config", "paths", "plant_flythrough.path")
    plant = ["--triangles", "20000"]
    cases = {
        "plant_orbit": (wall, [*plant, "--path", orbit, "--frame", "3", "--rate", "30"]),
        "plant_orbit_next": (wall, [*plant, "--path", orbit, "--frame", "4", "--rate", "30"]),
        "plant_walk": (wall, [*plant, "--path", walk, "--frame", "20", "--rate", "10"]),
        "plant_orbit_tile2": (wall, [*plant, "--path", orbit, "--frame", "3", "--rate", "30", "--tile", "2"]),
        "colours_back_faces_draw": (common.WALL, ["--mesh", mesh, *common.MESH_CAMERA, "--back-faces", "draw"]),
        "colours_back_faces_auto": (common.WALL, ["--mesh", mesh, *common.MESH_CAMERA, "--back-faces", "auto"]),
    }
    walk_frame = ["--path", walk, "--frame", "20", "--rate", "10"]
    cases["dataset_plant_walk"] = (wall, ["--dataset", datasets["plant"], *walk_frame])
    cases["dataset_plant_walk_lod"] = (wall, ["--dataset", datasets["plant"], *walk_frame, "--lod-error-px", "2"])
    cases["dataset_colours"] = (common.WALL, ["--dataset", datasets["colours"], *common.MESH_CAMERA])
    if "bunny" in datasets:
        cases["dataset_bunny"] = (wall, ["--dataset", datasets["bunny"]])  # the fitted view
    return cases


def over_threshold(a, b):
    """(pixels of a and b differing by more than THRESHOLD, total pixels), by idiff."""
    diff = subprocess.run([common.IDIFF, "-warn", "0", "-warnpercent", "0", "-fail", str(THRESHOLD), "-failpercent",
                           "0", a, b], capture_output=True, text=True)
    print(diff.stdout, end="", flush=True)
    common.check(diff.returncode <= 2, "idiff compared %s and %s" % (os.path.basename(a), os.path.basename(b)))
    over = 0
    for line in diff.stdout.splitlines():
        words = line.split()
        if len(words) >= 5 and words[1] == "pixels" and words[3] == "over" and abs(float(words[4]) - THRESHOLD) < 1e-5:
            over = int(words[0])
    width, height = common.image_size(b)
    return over, width * height


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bin", required=True, help="directory of tessera-render")
    parser.add_argument("--out", required=True, help="directory for the images (emptied first)")
    parser.add_argument("--source", required=True, help="the source tree (its config/)")
    parser.add_argument("--idiff", default="idiff", help="OpenImageIO's idiff (openimageio-tools)")
    args = parser.parse_args()
    common.IDIFF = args.idiff

    env = common.software_gl_env()
    shutil.rmtree(args.out, ignore_errors=True)
    os.makedirs(args.out)
    mesh = os.path.join(args.out, "box_and_tube_colours.obj")
    coloured_mesh(mesh)

    datasets = {}
    inputs = {"plant": "plant:20000:1", "colours": mesh}
    bunny = os.path.join(args.source, "..", "shared", "data", "models", "stanford-bunny.obj")
    if os.path.exists(bunny):
        inputs["bunny"] = bunny
    else:
        print("the Stanford bunny (%s) is not here: its dataset case is left out" % bunny, flush=True)
    for name, source in inputs.items():
        datasets[name] = os.path.join(args.out, name + ".tess")
        status = common.run([os.path.join(args.bin, "tessera-build"), source, "-o", datasets[name],
                             "--max-triangles-per-leaf", "2000"], env)
        common.check(status == 0, "tessera-build made a dataset of %s" % os.path.basename(source))
    cases = scenes(args.source, mesh, datasets)

    images = {}
    for name, (wall, scene) in cases.items():
        for renderer in ("gl", "embree"):
            image = os.path.join(args.out, "%s_%s.png" % (name, renderer))
            status = common.run([os.path.join(args.bin, "tessera-render"), "--wall", wall, *scene, "--renderer",
                                 renderer, "--output", image], env)
            common.check(status == 0 and os.path.exists(image), "tessera-render --renderer %s drew %s" % (renderer, name))
            images[name, renderer] = image

    # Every pair is compared and printed before the verdict.
    outside = []
    for name in cases:
        over, total = over_threshold(images[name, "embree"], images[name, "gl"])
        print("%s: %d of %d pixels (%.3f%%) differ by more than %.2f" % (name, over, total, 100.0 * over / total,
                                                                          THRESHOLD), flush=True)
        if over > MAX_SHARE * total:
            outside.append(name)
    common.check(not outside, "every ray-traced image equals the GL one within %.1f%% of the pixels over %.2f%s"
                 % (100 * MAX_SHARE, THRESHOLD, "; outside: " + ", ".join(outside) if outside else ""))

    # The comparison can fail: a different frame of the same orbit.
    over, total = over_threshold(images["plant_orbit", "embree"], images["plant_orbit_next", "gl"])
    print("ray-traced orbit frame 3 against GL's frame 4: %d of %d pixels (%.3f%%)" % (over, total,
                                                                                         100.0 * over / total))
    common.check(over > 10 * MAX_SHARE * total, "another frame's image is far outside the tolerance")


if __name__ == "__main__":
    main()
