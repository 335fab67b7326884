#!/usr/bin/env python3
"""Scaling from 1 to N servers; run by scripts/bench_scaling.sh, which
documents the options.

One scene (the generated plant, or a mesh file given with --mesh), its
dataset and one camera path on walls of 1, 2, 4 and 8 servers (grids 1x1,
2x1, 2x2, 4x2), in two modes:
  strong  the total resolution is fixed (2560x2048 by default) and split into
          more, smaller tiles; the wall's size and so the view stay the same
  weak    the tile resolution is fixed (1280x1024 by default) and the wall
          grows by whole tiles of the same physical size (iWalk's clusters):
          more pixels, and a wider view where the grid widens
Each wall runs the out-of-core servers on the dataset and, on the same
frames, the in-memory draw-everything path of the same triangles (the
speed-up as a ratio in one run). A scene given without a path plays its
generated orbit, fitted once to the first wall and replayed on every wall.
The 2x2 wall is the same in both modes with the default sizes and runs once.

Figures per wall, over the frames after the warm-up:
  frame time      the slowest tile's camera-to-swap time, median and p95
                  (wall clock: on a machine with fewer cores than servers it
                  cannot show the speed-up)
  barrier wait    per frame the mean over tiles of the time a tile waited at
                  the swap barrier for the slowest one; median over frames
  CPU per frame   process CPU time of a tile from camera to finished image
                  (rendering, visibility, fetch and link threads; the
                  barrier's polling excluded): mean over tiles and frames,
                  and the mean over frames of the slowest tile's. Their ratio
                  is the load imbalance. These do not depend on how many
                  cores the machine has, so they predict a real cluster where
                  each server has its own.
  predicted       speed-up = CPU of the slowest tile on 1 server / on N
                  servers; strong efficiency = speed-up / N (ideal 1: each
                  of N servers does 1/N of the work), weak efficiency = the
                  speed-up itself (ideal 1: each server does what one did)
  duplication     triangles drawn summed over the tiles against one
                  server's (sort-first draws a primitive once per tile it
                  overlaps); in weak mode the view itself grows with the
                  wall, so the ratio also counts the larger view
  bytes read      from disk per server (on demand + prefetch), mean and max
"""

import argparse
import csv
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import wall_bench as wb  # noqa: E402

# Servers -> (columns, rows).
GRIDS = {1: (1, 1), 2: (2, 1), 4: (2, 2), 8: (4, 2)}
PIXEL_M = 0.000625  # physical pixel pitch of the generated walls (the default wall's: 1.6 m / 2560 px)

COLUMNS = [
    ("scene", "scene", 0), ("mode", "mode", 0), ("servers", "servers", 0), ("grid", "grid", 0),
    ("tile_px", "tile px", 0),
    ("run", "run", 0), ("frame_ms_median", "frame ms med", 1), ("frame_ms_p95", "p95", 1),
    ("fps_median", "fps", 2), ("barrier_ms_median", "barrier ms", 1), ("cpu_ms_mean", "CPU ms mean", 1),
    ("cpu_ms_max", "CPU ms max", 1), ("imbalance", "imbalance", 2), ("predicted_speedup", "pred. speed-up", 2),
    ("efficiency", "efficiency", 2), ("wall_speedup", "wall speed-up", 2), ("duplication", "tri dup", 2),
    ("read_mib_per_server_mean", "read MiB/srv", 1), ("read_mib_per_server_max", "max", 1),
    ("ooc_speedup", "vs everything", 2),
]
CSV_COLUMNS = ["scene", "path", "path_file", "mode", "servers", "grid", "tile_px", "wall_px", "run",
               "server_options", "frames", "measured_frames", "frame_ms_median", "frame_ms_p95", "fps_median",
               "barrier_ms_median", "barrier_ms_max_median", "cpu_ms_mean", "cpu_ms_max", "imbalance",
               "predicted_speedup", "efficiency", "wall_speedup", "triangles_sum_median", "duplication",
               "read_mib_per_server_mean", "read_mib_per_server_max", "stall_frames_pct", "peak_rss_mib_max",
               "ooc_speedup", "elapsed_s"]


def write_wall(file_name, name, columns, rows, tile_w, tile_h, pitch_m):
    """A bezel-free wall of columns x rows tiles of tile_w x tile_h pixels,
    each pixel pitch_m wide and high, centred on x = 0 in the z = 0 plane."""
    width_m, height_m = columns * tile_w * pitch_m, rows * tile_h * pitch_m
    wall = {
        "name": name,
        "wall": {
            "bottom_left_m": [-width_m / 2, 0.0, 0.0],
            "bottom_right_m": [width_m / 2, 0.0, 0.0],
            "top_left_m": [-width_m / 2, height_m, 0.0],
            "columns": columns,
            "rows": rows,
            "tile_pixels": [tile_w, tile_h],
            "bezel_m": [0.0, 0.0],
        },
    }
    with open(file_name, "w") as f:
        json.dump(wall, f, indent=2)
        f.write("\n")


def walls(args, out_dir):
    """[(mode, servers, wall file)] of the sweep; a wall that both modes would
    run identically is written once and listed under both."""
    os.makedirs(out_dir, exist_ok=True)
    made = {}
    entries = []
    total_w, total_h = args.total_px
    tile_w, tile_h = args.tile_px
    for mode in args.modes:
        for servers in args.servers:
            columns, rows = GRIDS[servers]
            if mode == "strong":
                if total_w % columns or total_h % rows:
                    raise wb.BenchError("--total-px %dx%d does not split into %dx%d tiles" %
                                        (total_w, total_h, columns, rows))
                w, h, pitch = total_w // columns, total_h // rows, PIXEL_M * 2560.0 / total_w
            else:
                w, h, pitch = tile_w, tile_h, PIXEL_M * 1280.0 / tile_w
            key = (columns, rows, w, h, round(pitch, 12))
            if key not in made:
                file_name = os.path.join(out_dir, "wall_%dx%d_%dx%d.json" % (columns, rows, w, h))
                write_wall(file_name, "%dx%d wall of %dx%d tiles (scaling benchmark)" % (columns, rows, w, h),
                           columns, rows, w, h, pitch)
                made[key] = file_name
            entries.append((mode, servers, made[key]))
    return entries


def tile_rows(stats_csv, warmup):
    """Per path frame k >= warmup: the rows of its tiles (dicts of floats).
    Frames the tiles drew again while the camera rested are left out."""
    frames = {}
    with open(stats_csv, newline="") as f:
        for row in csv.DictReader(f):
            if wb.drawn_at_rest(row):
                continue
            k = int(row["seq"]) - 1
            if k >= warmup:
                frames.setdefault(k, []).append({key: float(row[key]) for key in (
                    "tile", "frame_ms", "barrier_ms", "cpu_ms", "triangles", "bytes_demand", "bytes_prefetch")})
    return frames


def figures(run, warmup):
    """The wall's figures of one run over its frames after the warm-up."""
    frames = tile_rows(os.path.join(run.out_dir, "stats.csv"), warmup)
    if not frames:
        raise wb.BenchError("%s: no frames after a warm-up of %d" % (run.spec.name, warmup))
    tiles = len(next(iter(frames.values())))
    frame_ms = [max(r["frame_ms"] for r in rows) for rows in frames.values()]
    cpu_mean = wb.mean(r["cpu_ms"] for rows in frames.values() for r in rows)
    cpu_max = wb.mean(max(r["cpu_ms"] for r in rows) for rows in frames.values())
    read = {}
    for rows in frames.values():
        for r in rows:
            read[r["tile"]] = read.get(r["tile"], 0.0) + r["bytes_demand"] + r["bytes_prefetch"]
    stalled = [k for k in frames if run.frames.get(k, {}).get("stalled")]
    return {
        "tiles": tiles,
        "measured_frames": len(frames),
        "frame_ms_median": wb.median(frame_ms),
        "frame_ms_p95": wb.percentile(frame_ms, 95),
        "fps_median": 1000.0 / wb.median(frame_ms),
        "barrier_ms_median": wb.median(wb.mean(r["barrier_ms"] for r in rows) for rows in frames.values()),
        "barrier_ms_max_median": wb.median(max(r["barrier_ms"] for r in rows) for rows in frames.values()),
        "cpu_ms_mean": cpu_mean,
        "cpu_ms_max": cpu_max,
        "imbalance": cpu_max / cpu_mean if cpu_mean > 0 else float("nan"),
        "triangles_sum_median": wb.median(sum(r["triangles"] for r in rows) for rows in frames.values()),
        "read_mib_per_server_mean": wb.mean(read.values()) / 2.0 ** 20,
        "read_mib_per_server_max": max(read.values()) / 2.0 ** 20,
        "stall_frames_pct": 100.0 * len(stalled) / len(frames),
        "peak_rss_mib_max": max(run.peak_rss_mib) if run.peak_rss_mib else float("nan"),
    }


def sweep(tools, args, scene, path_given):
    entries = walls(args, os.path.join(args.out, "walls"))
    label, path = wb.resolve_path(tools, scene, path_given, entries[0][2], os.path.join(args.out, "paths"))
    dataset = scene.dataset
    frames = args.frames or wb.path_frame_count(path, args.rate)
    if frames <= args.warmup:
        raise wb.BenchError("--frames %d leaves nothing after --warmup %d" % (frames, args.warmup))
    extra = " ".join(args.server_args).split()
    kinds = [("out of core", ["--dataset", dataset], extra)]
    if not args.no_baseline:
        kinds.append(("draw everything", scene.memory_args, []))
    print("%s path (%s): %d frames at %g Hz, the first %d not measured; %d walls x %d runs" % (
        label, wb.shown(path), frames, args.rate, args.warmup, len({w for _, _, w in entries}),
        len(kinds)))
    done = {}  # (wall file, run) -> figures
    rows = []
    for mode, servers, wall in entries:
        tiles, wall_w, wall_h = wb.wall_tiles(wall)
        columns, rows_ = GRIDS[servers]
        for run_name, drawn, server_args in kinds:
            key = (wall, run_name)
            if key not in done:
                tag = "%s_%d_%s" % (os.path.splitext(os.path.basename(wall))[0], servers,
                                    "ooc" if run_name == "out of core" else "everything")
                spec = wb.RunSpec("%d servers (%dx%d), %s" % (servers, columns, rows_, run_name), wall=wall, path=path,
                                  rate_hz=args.rate, frames=frames, scene=drawn, server_args=server_args)
                run = wb.run_wall(tools, spec, os.path.join(args.out, "runs", tag))
                done[key] = dict(figures(run, args.warmup), server_options=spec.describe(), elapsed_s=run.elapsed_s)
            row = dict(done[key], scene=scene.name, path=label, path_file=path, mode=mode, servers=servers,
                       grid="%dx%d" % (columns, rows_), tile_px="%dx%d" % (wall_w // columns, wall_h // rows_),
                       wall_px="%dx%d" % (wall_w, wall_h), run=run_name, frames=frames)
            rows.append(row)
    add_ratios(rows)
    return rows


def add_ratios(rows):
    """Speed-ups, efficiency and duplication against the 1-server row of the
    same mode and run, and the out-of-core speed-up against draw-everything
    on the same wall."""
    one = {(r["mode"], r["run"]): r for r in rows if r["servers"] == 1}
    same_wall = {(r["mode"], r["servers"], r["run"]): r for r in rows}
    for r in rows:
        base = one.get((r["mode"], r["run"]))
        if base:
            r["predicted_speedup"] = base["cpu_ms_max"] / r["cpu_ms_max"] if r["cpu_ms_max"] > 0 else float("nan")
            r["efficiency"] = r["predicted_speedup"] / (r["servers"] if r["mode"] == "strong" else 1)
            r["wall_speedup"] = base["frame_ms_median"] / r["frame_ms_median"]
            r["duplication"] = (r["triangles_sum_median"] / base["triangles_sum_median"]
                                if base["triangles_sum_median"] > 0 else float("nan"))
        everything = same_wall.get((r["mode"], r["servers"], "draw everything"))
        if everything and r["run"] == "out of core":
            r["ooc_speedup"] = everything["frame_ms_median"] / r["frame_ms_median"]


def plot_scaling(rows, png, title):
    """scaling.png: per mode, frame time (wall clock, and the slowest tile's
    CPU time that predicts a cluster) and efficiency against server count."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return wb.NotPlotted("python3-matplotlib is not installed; scripts/setup.sh installs it")
    modes = sorted({r["mode"] for r in rows}, key=lambda m: m != "strong")
    runs = sorted({r["run"] for r in rows}, key=lambda n: n != "out of core")
    fig, axes = plt.subplots(2, len(modes), figsize=(7 * len(modes), 10), squeeze=False)
    styles = {"out of core": ("tab:blue", "o"), "draw everything": ("tab:gray", "s")}
    for col, mode in enumerate(modes):
        time_ax, eff_ax = axes[0][col], axes[1][col]
        servers_all = sorted({r["servers"] for r in rows if r["mode"] == mode})
        for run in runs:
            picked = sorted((r for r in rows if r["mode"] == mode and r["run"] == run), key=lambda r: r["servers"])
            if not picked:
                continue
            color, marker = styles.get(run, ("tab:green", "^"))
            xs = [r["servers"] for r in picked]
            time_ax.plot(xs, [r["frame_ms_median"] for r in picked], color=color, marker=marker,
                         label="%s: frame time (wall clock, median)" % run)
            time_ax.plot(xs, [r["cpu_ms_max"] for r in picked], color=color, marker=marker, ls="--",
                         label="%s: slowest tile's CPU per frame (predicts a cluster)" % run)
            eff_ax.plot(xs, [r.get("efficiency", float("nan")) for r in picked], color=color, marker=marker,
                        label="%s: efficiency from CPU times" % run)
            eff_ax.plot(xs, [1.0 / r["imbalance"] for r in picked], color=color, marker=marker, ls=":",
                        label="%s: 1 / load imbalance" % run)
        if mode == "strong" and servers_all:
            base = [r for r in rows if r["mode"] == mode and r["servers"] == servers_all[0] and r["run"] == runs[0]]
            if base:
                time_ax.plot(servers_all, [base[0]["cpu_ms_max"] * servers_all[0] / s for s in servers_all],
                             color="black", lw=0.8, ls="-.", label="ideal (CPU / servers)")
        eff_ax.axhline(1.0, color="black", lw=0.8, ls="-.", label="ideal")
        for ax in (time_ax, eff_ax):
            ax.set_xscale("log", base=2)
            ax.set_xticks(servers_all)
            ax.set_xticklabels([str(s) for s in servers_all])
            ax.set_xlabel("servers (tiles)")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
        time_ax.set_yscale("log")
        time_ax.set_ylabel("ms per frame (log scale)")
        time_ax.set_title("%s scaling: frame time" % mode, fontsize=10)
        top = max([e for e in (r.get("efficiency", 0.0) for r in rows if r["mode"] == mode) if e == e] + [1.0])
        eff_ax.set_ylim(0, 1.15 * top + 0.05)
        eff_ax.set_ylabel("efficiency")
        eff_ax.set_title("%s scaling: efficiency (%s)" % (
            mode, "speed-up / servers" if mode == "strong" else "CPU of 1 server / slowest of N"), fontsize=10)
    fig.suptitle(title, fontsize=9, wrap=True)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return True


def check_outputs(out_dir, expected_rows, plotted, scene_name, floors):
    """The outputs exist, parse and name the scene on every row; with
    `floors` (the small mode on the plant), the figures clear check_floors."""
    problems = []
    try:
        with open(os.path.join(out_dir, "scaling.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        if len(rows) != expected_rows:
            problems.append("scaling.csv has %d rows, expected %d" % (len(rows), expected_rows))
        for row in rows:
            if row["scene"] != scene_name:
                problems.append("scaling.csv row %s %s %s names scene %r, not %r" %
                                (row["mode"], row["servers"], row["run"], row["scene"], scene_name))
            for key in ("frame_ms_median", "frame_ms_p95", "barrier_ms_median", "cpu_ms_mean", "cpu_ms_max",
                        "imbalance", "predicted_speedup", "efficiency", "duplication", "read_mib_per_server_mean"):
                float(row[key])
            if int(row["servers"]) == 1 and abs(float(row["efficiency"]) - 1.0) > 1e-9:
                # 1 by construction when the ratios take the right base row: a
                # base of the other run gives 0.96 on the small mode
                problems.append("%s: the 1-server efficiency is %s, not 1" % (row["mode"], row["efficiency"]))
        with open(os.path.join(out_dir, "scaling_table.txt")) as f:
            if scene_name not in f.read():
                problems.append("scaling_table.txt does not name %s" % scene_name)
        if plotted:
            with open(os.path.join(out_dir, "scaling.png"), "rb") as f:
                if f.read(8) != b"\x89PNG\r\n\x1a\n":
                    problems.append("scaling.png is not a PNG")
        else:
            print("check: no plot to check (%s)" % plotted.reason)
        if floors:
            problems += check_floors(rows)
    except (OSError, KeyError, ValueError) as e:
        problems.append(str(e))
    for p in problems:
        print("check: " + p, file=sys.stderr)
    print("check: outputs %s" % ("parse and clear the floors" if not problems and floors else
                                 "parse" if not problems else "FAILED"))
    return 1 if problems else 0


# The small mode's floors (bench_scaling.sh --small: the 300k plant, 12
# frames of the interior walk, 2 of warm-up; strong 640x512 in all, weak
# 320x256 tiles; 1, 2, 4, 8 servers). Measured in four runs on 2 shared
# cores before they were set (the work counts came out the same each time;
# for the CPU figures the worst of the four is given at each bound).
#
# Duplication (triangles drawn summed over the tiles against one server's)
# is a work count, not a time. Every triangle the wall shows lies in some
# tile, so a correct split draws at least one server's (1.38 to 1.59 at 2
# servers); tiles that draw nothing pull it under 1. Each tile draws only
# what its part of the view holds: 0.56 to 0.80 N measured, N when every
# tile draws the whole wall's view (frusta not split: 2, 4 and 8 measured
# with every tile's frustum made the wall's).
DUPLICATION_FLOOR = 1.0
DUPLICATION_CEILING_PER_SERVER = 0.9
# Strong mode, the predicted speed-up (CPU of the slowest tile, 1 server
# against N): 1.53 / 1.67 / 2.42 at least at 2 / 4 / 8 servers; tiles that
# do not split the work give about 1 (1.15 and 1.13 drawing everything with
# every tile's frustum made the wall's; 1.01 and 0.5 when one tile draws 2 N
# times).
STRONG_SPEEDUP_FLOOR = 1.2
# Weak mode, efficiency (1 server's CPU against the slowest of N; each tile
# keeps one server's pixels): 1.22 at least; one tile doing the work of 2 N
# gives 0.36 and 0.45 at 4 and 8 servers, CPU figures that count the wait
# at the barrier (wall-clock frame times) 0.35 to 0.50.
WEAK_EFFICIENCY_FLOOR = 0.5


# Load imbalance (slowest tile's CPU over the mean): at most N by
# construction, N when one tile does all the work; measured at most 1.12 /
# 1.46 / 1.86 at 2 / 4 / 8 servers, and 1.59 / 3.17 / 5.78 when one tile
# draws 2 N times.
def imbalance_ceiling(servers):
    return (servers + 1) / 2.0


def check_floors(rows):
    """The small mode's floors, per row of 2 or more servers; returns the misses."""
    floors = wb.Floors()
    for row in rows:
        servers = int(row["servers"])
        if servers < 2:
            continue
        what = "%s, %d servers, %s:" % (row["mode"], servers, row["run"])
        duplication = wb.figure(row, "duplication")
        floors.at_least(what + " duplication", duplication, DUPLICATION_FLOOR)
        floors.at_most(what + " duplication", duplication, DUPLICATION_CEILING_PER_SERVER * servers)
        floors.at_most(what + " load imbalance", wb.figure(row, "imbalance"), imbalance_ceiling(servers))
        if row["mode"] == "strong":
            floors.at_least(what + " predicted speed-up", wb.figure(row, "predicted_speedup"), STRONG_SPEEDUP_FLOOR)
        else:
            floors.at_least(what + " efficiency", wb.figure(row, "efficiency"), WEAK_EFFICIENCY_FLOOR)
    return floors.missed


def parse_px(text):
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError("%r: expected WIDTHxHEIGHT, e.g. 1280x1024" % text)
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError("%r: sizes must be positive" % text)
    return w, h


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.environ.get("TESSERA_BUILD_DIR", os.path.join(wb.ROOT, "build")))
    ap.add_argument("--out", default=os.path.join(wb.ROOT, "out", "bench_scaling"))
    # The draw-everything baseline holds the whole scene in every server: 20M
    # triangles take 2.1 GiB a server, so the plant's 10M keeps 8 servers within 12 GiB.
    wb.add_scene_options(ap, 10000000)
    ap.add_argument("--path", help="the plant's interior (its default) or exterior, or a .path file (default for "
                                   "another scene: its generated orbit)")
    ap.add_argument("--rate", type=float, default=10.0, help="path frames per second of path time")
    ap.add_argument("--frames", type=int, default=100, help="frames of the path (0: all of it)")
    ap.add_argument("--warmup", type=int, default=5, help="first frames left out of the figures (cold caches)")
    ap.add_argument("--servers", default="1,2,4,8", help="comma-separated server counts among 1, 2, 4, 8")
    ap.add_argument("--modes", default="strong,weak", help="comma-separated: strong, weak")
    ap.add_argument("--total-px", type=parse_px, default=(2560, 2048), help="strong mode: the wall's pixels")
    ap.add_argument("--tile-px", type=parse_px, default=(1280, 1024), help="weak mode: each tile's pixels")
    ap.add_argument("--server-args", action="append", default=[],
                    help="more tessera-server options (repeatable) for the out-of-core runs")
    ap.add_argument("--no-baseline", action="store_true", help="skip the in-memory draw-everything runs")
    ap.add_argument("--small", action="store_true",
                    help="the small mode (scripts/bench_scaling.sh --small sets it): --check holds it to its floors")
    ap.add_argument("--check", action="store_true",
                    help="after the run, check that the outputs parse and name the scene; with --small on the small "
                         "mode's plant (plant:300000:1), that its figures clear the floors (check_floors)")
    args = ap.parse_args(argv)
    try:
        args.servers = sorted({int(s) for s in args.servers.split(",") if s.strip()})
    except ValueError:
        ap.error("--servers %r: expected a comma-separated list of 1, 2, 4, 8" % args.servers)
    if not args.servers or any(s not in GRIDS for s in args.servers):
        ap.error("--servers: each count must be one of %s" % ", ".join(str(s) for s in sorted(GRIDS)))
    args.modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    if not args.modes or any(m not in ("strong", "weak") for m in args.modes):
        ap.error("--modes: strong, weak or both")

    try:
        tools = wb.Tools(args.build_dir)
        os.makedirs(args.out, exist_ok=True)
        scene = wb.resolve_scene(tools, args, baseline=not args.no_baseline)
        rows = sweep(tools, args, scene, args.path)
    except wb.BenchError as e:
        print("bench_scaling: %s" % e, file=sys.stderr)
        return 1

    csv_file = os.path.join(args.out, "scaling.csv")
    wb.write_csv(csv_file, CSV_COLUMNS, rows)
    title = ("Scaling: %s, %s path, %d frames at %g Hz (first %d not measured); strong: "
             "%dx%d pixels in all; weak: %dx%d per tile; %d cores on this machine"
             % (scene.description, rows[0]["path"], rows[0]["frames"], args.rate, args.warmup, args.total_px[0],
                args.total_px[1], args.tile_px[0], args.tile_px[1], os.cpu_count() or 0))
    wb.write_table(os.path.join(args.out, "scaling_table.txt"), title, COLUMNS, rows)
    png = os.path.join(args.out, "scaling.png")
    plotted = plot_scaling(rows, png, title)
    print("CSV: %s, table: %s, plot: %s" % (csv_file, os.path.join(args.out, "scaling_table.txt"),
                                           png if plotted else "not drawn (" + plotted.reason + ")"))
    if args.check:
        return check_outputs(args.out, len(rows), plotted, scene.name, args.small and scene.name == wb.SMALL_SCENE)
    return 0


if __name__ == "__main__":
    sys.exit(main())
