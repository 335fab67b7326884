#!/usr/bin/python3
"""Generates the peer benchmark's point cloud: two noisy shells and a knot.

N coloured points in three parts, written as one binary little-endian PLY
with a single `vertex` element (float x, y, z; uchar red, green, blue) and no
faces:

  - an inner spherical shell of radius 1.0 and an outer one of radius 1.6,
    each with Gaussian radial noise of 1.5 % of its radius, coloured by
    latitude (inner: blue to cyan; outer: orange to yellow);
  - a trefoil knot tube of radius 0.12 about the curve
        c(t) = 0.7 (sin t + 2 sin 2t, cos t - 2 cos 2t, -sin 3t),
    which loops through both shells, filled radially with a little noise
    and coloured by t around the hue circle.

The points are split between the parts in proportion to their areas, so the
three are sampled about equally densely. They are written part after part,
in chunks of CHUNK points: chunk k of part p draws from a generator seeded
with (seed, p, k), so the file depends only on N and the seed, and memory
stays at a few chunks whatever N.

The header carries `comment mean_spacing S`: sqrt(total area / N), the mean
distance between neighbouring points on the surfaces, which
paraview_points.py takes as the Point Gaussian radius.

    /usr/bin/python3 bench/peer/shells_knot.py --points 10000000 --output out/peer/shells_knot_10M.ply
"""

import argparse
import math
import os
import sys
import time

import numpy as np

CHUNK = 1 << 20  # points a chunk; part of the seed, so fixed

INNER_RADIUS = 1.0
OUTER_RADIUS = 1.6
SHELL_NOISE = 0.015  # radial noise, a share of the shell's radius
KNOT_SCALE = 0.7
TUBE_RADIUS = 0.12
TUBE_NOISE = 0.1  # radial noise, a share of the tube's radius

VERTEX_DTYPE = np.dtype([
    ("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
    ("red", "u1"), ("green", "u1"), ("blue", "u1"),
])


def knot_curve(t):
    """The trefoil's centre line and its unit tangent at parameters t."""
    s = KNOT_SCALE
    c = np.stack([s * (np.sin(t) + 2.0 * np.sin(2.0 * t)),
                  s * (np.cos(t) - 2.0 * np.cos(2.0 * t)),
                  -s * np.sin(3.0 * t)], axis=1)
    d = np.stack([s * (np.cos(t) + 4.0 * np.cos(2.0 * t)),
                  s * (-np.sin(t) + 4.0 * np.sin(2.0 * t)),
                  -3.0 * s * np.cos(3.0 * t)], axis=1)
    return c, d / np.linalg.norm(d, axis=1, keepdims=True)


def knot_length(samples=1 << 16):
    """The centre line's length, by the trapezoid rule on |c'(t)|."""
    t = np.linspace(0.0, 2.0 * math.pi, samples + 1)
    s = KNOT_SCALE
    speed = s * np.sqrt((np.cos(t) + 4.0 * np.cos(2.0 * t)) ** 2
                        + (-np.sin(t) + 4.0 * np.sin(2.0 * t)) ** 2
                        + (3.0 * np.cos(3.0 * t)) ** 2)
    return float(np.trapz(speed, t))


def part_areas():
    """Surface area of each part: inner shell, outer shell, knot tube."""
    return [4.0 * math.pi * INNER_RADIUS ** 2,
            4.0 * math.pi * OUTER_RADIUS ** 2,
            2.0 * math.pi * TUBE_RADIUS * knot_length()]


def part_counts(n):
    """Points a part, proportional to its area, adding up to n."""
    areas = part_areas()
    total = sum(areas)
    counts = [int(n * a / total) for a in areas]
    counts[1] += n - sum(counts)  # the remainder to the largest part
    return counts


def hsv_to_rgb(h, s, v):
    """Vectorised HSV (all in [0, 1]) to uchar RGB, an (m, 3) array."""
    h = (h % 1.0) * 6.0
    i = np.floor(h).astype(np.int64) % 6
    f = h - np.floor(h)
    p = v * (1.0 - s)
    q = v * (1.0 - s * f)
    t = v * (1.0 - s * (1.0 - f))
    choices = [
        np.stack([v, t, p], axis=1), np.stack([q, v, p], axis=1),
        np.stack([p, v, t], axis=1), np.stack([p, q, v], axis=1),
        np.stack([t, p, v], axis=1), np.stack([v, p, q], axis=1),
    ]
    rgb = np.zeros((h.shape[0], 3))
    for k, c in enumerate(choices):
        rgb[i == k] = c[i == k]
    return np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)


def shell_chunk(rng, m, radius, hue_from, hue_to):
    """m points of a noisy shell; hue runs from pole to pole by latitude."""
    d = rng.standard_normal((m, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = radius * (1.0 + SHELL_NOISE * rng.standard_normal(m))
    xyz = d * r[:, None]
    lat = 0.5 * (d[:, 2] + 1.0)  # 0 at the south pole, 1 at the north
    hue = hue_from + (hue_to - hue_from) * lat
    value = 0.75 + 0.25 * (r / radius - 1.0) / (3.0 * SHELL_NOISE)  # a little shading by depth
    rgb = hsv_to_rgb(hue, np.full(m, 0.85), np.clip(value, 0.5, 1.0))
    return xyz, rgb


def knot_chunk(rng, m):
    """m points of the knot tube, hue by the curve's parameter."""
    t = rng.uniform(0.0, 2.0 * math.pi, m)
    c, tangent = knot_curve(t)
    # A random direction normal to the tangent: a Gaussian vector less its
    # tangential part, normalised (uniform around the tube).
    g = rng.standard_normal((m, 3))
    g -= tangent * np.sum(g * tangent, axis=1, keepdims=True)
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    r = TUBE_RADIUS * (1.0 + TUBE_NOISE * rng.standard_normal(m))
    xyz = c + g * r[:, None]
    rgb = hsv_to_rgb(t / (2.0 * math.pi), np.full(m, 0.9), np.full(m, 1.0))
    return xyz, rgb


PARTS = [
    ("inner shell", lambda rng, m: shell_chunk(rng, m, INNER_RADIUS, 0.66, 0.50)),
    ("outer shell", lambda rng, m: shell_chunk(rng, m, OUTER_RADIUS, 0.05, 0.16)),
    ("trefoil knot", knot_chunk),
]


def header(n, spacing, seed):
    return ("ply\n"
            "format binary_little_endian 1.0\n"
            f"comment shells_knot seed {seed}\n"
            f"comment mean_spacing {spacing:.9g}\n"
            f"element vertex {n}\n"
            "property float x\n"
            "property float y\n"
            "property float z\n"
            "property uchar red\n"
            "property uchar green\n"
            "property uchar blue\n"
            "end_header\n").encode("ascii")


def generate(n, seed, output, quiet=False):
    counts = part_counts(n)
    spacing = math.sqrt(sum(part_areas()) / n) if n > 0 else 0.0
    tmp = output + ".part"
    start = time.monotonic()
    written = 0
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    with open(tmp, "wb") as f:
        f.write(header(n, spacing, seed))
        for p, ((name, make), count) in enumerate(zip(PARTS, counts)):
            for k in range(0, (count + CHUNK - 1) // CHUNK):
                m = min(CHUNK, count - k * CHUNK)
                rng = np.random.default_rng([seed, p, k])
                xyz, rgb = make(rng, m)
                rec = np.empty(m, dtype=VERTEX_DTYPE)
                rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
                rec["red"], rec["green"], rec["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
                rec.tofile(f)
                lo = np.minimum(lo, xyz.min(axis=0))
                hi = np.maximum(hi, xyz.max(axis=0))
                written += m
                if not quiet and (k % 8 == 7 or written == n):
                    el = time.monotonic() - start
                    print(f"shells_knot: {written}/{n} points ({100.0 * written / n:.0f} %), "
                          f"{el:.1f} s", flush=True)
    os.replace(tmp, output)
    el = time.monotonic() - start
    size = os.path.getsize(output)
    print(f"shells_knot: wrote {output}: {n} points, {size / 2 ** 20:.1f} MiB, {el:.1f} s")
    for (name, _), count in zip(PARTS, counts):
        print(f"  {name:13s} {count:>11d} points")
    print(f"  bounds        x [{lo[0]:.3f}, {hi[0]:.3f}]  y [{lo[1]:.3f}, {hi[1]:.3f}]  "
          f"z [{lo[2]:.3f}, {hi[2]:.3f}]")
    print(f"  mean spacing  {spacing:.6g}")


def main(argv=None):
    ap = argparse.ArgumentParser(
        description="Write N coloured points (two noisy concentric shells and a trefoil knot "
                    "tube) as a binary little-endian PLY with no faces. Deterministic: the file "
                    "depends only on --points and --seed.")
    ap.add_argument("--points", type=int, default=10_000_000, help="number of points (default 10000000)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--output", "-o", default="shells_knot.ply", help="PLY file to write")
    ap.add_argument("--quiet", action="store_true", help="print only the summary")
    args = ap.parse_args(argv)
    if args.points < 1:
        ap.error("--points must be at least 1")
    if args.seed < 0:
        ap.error("--seed must not be negative")
    out_dir = os.path.dirname(os.path.abspath(args.output))
    os.makedirs(out_dir, exist_ok=True)
    generate(args.points, args.seed, args.output, args.quiet)
    return 0


if __name__ == "__main__":
    sys.exit(main())
