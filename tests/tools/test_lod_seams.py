"""Seams between levels of detail: where the selection draws neighbouring
nodes at different levels (a leaf at level 0 beside a coarser one, an inner
node's HLOD beside leaves), the surface must not open. tessera-render
--lod-error-px draws the levels the tile servers choose (test_ooc_lod.py
checks that the tiles draw exactly that); its image of a closed surface, and
of the plant's ground, must show no background inside the silhouette of the
finest levels.

"Inside" leaves out a band along the finest image's silhouette as wide as the
threshold (rounded up) plus one pixel: there a coarser level may pull the
silhouette in by up to its error, which is allowed. A background pixel of the
coarser image with no finest-image background within that many pixels is a
hole; PINHOLES isolated ones are allowed (below). The check is run on the isosurface generator's blobs (closed surfaces
of many sizes), on the plant (its ground under everything) and, when
../shared/data/models is there, on the Stanford bunny; at thresholds where
the image holds coarser levels beside finer ones (on the isosurface, inner
nodes' HLODs beside leaves).

It can fail: against the finest image a second later on the orbit (the
camera turned), holes appear where the skyline moved.

  test_lod_seams.py --bin DIR --out DIR --source DIR
"""

import argparse
import math
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import test_reference_images as common  # noqa: E402  (software GL, running tessera-render, checks)

# Isolated background pixels allowed an image: each node's positions are
# 16 bits over its own box, so a vertex two nodes share lands up to half a
# step apart in each, and a pixel centre can fall through the sliver between
# them (measured: one pixel on the isosurface at 8 px, none elsewhere). A seam
# that opens shows lines of them: inner levels simplified with free borders
# (what the builder did before this test) left 11 at 2 px on the isosurface.
PINHOLES = 2


def read_ppm(path):
    """(width, height, bytes) of a binary PPM (P6, 8 bits)."""
    with open(path, "rb") as f:
        data = f.read()
    fields, at = [], 0
    while len(fields) < 4:  # magic, width, height, maxval; '#' comments skipped
        while data[at:at + 1].isspace():
            at += 1
        if data[at:at + 1] == b"#":
            at = data.index(b"\n", at) + 1
            continue
        end = at
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[at:end])
        at = end
    common.check(fields[0] == b"P6" and fields[3] == b"255", "%s is an 8-bit binary PPM" % path)
    width, height = int(fields[1]), int(fields[2])
    return width, height, data[at + 1:at + 1 + 3 * width * height]


def pixels(png, out):
    """The RGB pixels of `png`, through oiiotool's PPM writer."""
    ppm = os.path.join(out, os.path.splitext(os.path.basename(png))[0] + ".ppm")
    common.check(subprocess.run(["oiiotool", png, "--ch", "R,G,B", "-d", "uint8", "-o", ppm]).returncode == 0,
                 "converted " + os.path.basename(png))
    return read_ppm(ppm)


def holes(finest, coarse, band):
    """Pixels where `coarse` shows the background and `finest` has no
    background within `band` pixels (Chebyshev). The background is the colour
    of the finest image's top-left pixel."""
    width, height, f = finest
    w2, h2, c = coarse
    common.check((width, height) == (w2, h2), "the two images have one size")
    bg = f[0:3]
    found = []
    for y in range(height):
        row = 3 * y * width
        for x in range(width):
            i = row + 3 * x
            if c[i:i + 3] != bg or f[i:i + 3] == bg:
                continue
            near = False
            for yy in range(max(0, y - band), min(height, y + band + 1)):
                r = 3 * yy * width
                for xx in range(max(0, x - band), min(width, x + band + 1)):
                    j = r + 3 * xx
                    if f[j:j + 3] == bg:
                        near = True
                        break
                if near:
                    break
            if not near:
                found.append((x, y))
    return found


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--source", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    env = common.software_gl_env()
    wall = os.path.join(args.source, "config", "wall_2x2_small.json")
    orbit = os.path.join(args.source, "config", "paths", "plant_orbit.path")
    models = os.path.join(args.source, "..", "shared", "data", "models")

    def build(source, name, leaf):
        dataset = os.path.join(args.out, name + ".tess")
        cmd = [os.path.join(args.bin, "tessera-build"), source, "-o", dataset, "--overwrite",
               "--max-triangles-per-leaf", str(leaf)]
        print("+ " + " ".join(cmd), flush=True)
        common.check(subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode == 0, "built " + name)
        return dataset

    def render(dataset, image, view, *extra):
        """Draws `image`; returns what tessera-render printed."""
        cmd = [os.path.join(args.bin, "tessera-render"), "--wall", wall, "--dataset", dataset, *view,
               "--output", image, *extra]
        print("+ " + " ".join(cmd), flush=True)
        result = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        print(result.stdout, end="", flush=True)
        if result.returncode == 1 and " platform: " in result.stdout:  # as common.run: no headless GL is a skip
            print("SKIP: tessera-render has no headless OpenGL context here (EGL and Mesa: scripts/setup.sh)")
            sys.exit(77)
        common.check(result.returncode == 0, "drew " + os.path.basename(image))
        return result.stdout

    cases = [("iso", build("iso:60000:1", "iso", 1500), []),
             ("plant", build("plant:60000:1", "plant", 1500), ["--path", orbit, "--frame", "3", "--rate", "30"])]
    bunny = os.path.join(models, "stanford-bunny.obj")
    if os.path.exists(bunny):
        cases.append(("bunny", build(bunny, "bunny", 2000), []))
    else:
        print("no %s (../shared/data/models is absent): the bunny is left out" % bunny, flush=True)

    for name, dataset, view in cases:
        finest_png = os.path.join(args.out, name + "_finest.png")
        render(dataset, finest_png, view)
        finest = pixels(finest_png, args.out)
        mixed = 0
        for px in (2.0, 4.0, 8.0):
            png = os.path.join(args.out, "%s_lod_%g.png" % (name, px))
            printed = render(dataset, png, view, "--lod-error-px", "%g" % px)
            m = re.search(r"(\d+) node levels \((\d+) of them inner-node HLODs\), (\d+) triangles at the finest", printed)
            common.check(m is not None, "tessera-render reports the levels it drew")
            drawn = int(re.search(r": (\d+) triangles drawn", printed).group(1))
            levels, inner, finest_triangles = int(m.group(1)), int(m.group(2)), int(m.group(3))
            if levels > 1 and drawn < finest_triangles:  # coarser levels beside finer ones
                mixed += 1
            band = int(math.ceil(px)) + 1
            found = holes(finest, pixels(png, args.out), band)
            print("%s at %g px: %d node levels (%d inner), %d of %d triangles; %d holes (background further than "
                  "%d px inside the finest silhouette)%s" % (name, px, levels, inner, drawn, finest_triangles,
                                                             len(found), band,
                                                             (": " + str(found[:8])) if found else ""), flush=True)
            isolated = all(max(abs(a[0] - b[0]), abs(a[1] - b[1])) > 1 for a in found for b in found if a != b)
            common.check(len(found) <= PINHOLES and isolated,
                         "%s at %g px: no hole (at most %d isolated pinholes)" % (name, px, PINHOLES))
        common.check(mixed > 0, "%s: some threshold drew coarser levels beside finer ones" % name)

    # The control: the finest image a second later on the orbit against this one's.
    plant = cases[1][1]
    moved_png = os.path.join(args.out, "plant_finest_later.png")
    render(plant, moved_png, ["--path", orbit, "--frame", "33", "--rate", "30"])
    moved = holes(pixels(os.path.join(args.out, "plant_finest.png"), args.out), pixels(moved_png, args.out), 3)
    print("control: the orbit a second later against this frame, %d holes at 3 px" % len(moved), flush=True)
    common.check(len(moved) > 20, "the check sees holes where the silhouette moved")


if __name__ == "__main__":
    main()
