#!/usr/bin/env python3
"""Out-of-core rendering against drawing everything; run by
scripts/bench_ooc.sh, which documents the options.

One scene (the generated plant, or a mesh file given with --mesh) and per
camera path (the plant's interior fly-through and exterior orbit; another
scene's generated orbit, or --path FILE), five wall runs on the same frames:
  draw everything   the scene in memory, every chunk in the frustum drawn
  out of core       the same scene as a dataset, the servers' defaults
  approximate       out of core with approximate visibility (PLP) and a
                    triangle budget per tile (--plp-budget)
  prefetch on/off   out of core under a frame-rate cap (slack for the
                    look-ahead thread), once with and once without prefetching
The first three capture the same frames; the out-of-core images are compared
with the draw-everything ones (share of correct pixels, PSNR, mean error).

A point cloud (--points, or --dataset of a point dataset) has no in-memory
path: "draw everything" is every point at the finest level, out of core,
each frame waiting for every level (its cache and GPU budgets from
--server-args), and the approximate run is a point budget per tile
(--plp-budget points, tessera-server --point-budget).

With --renderer embree the out-of-core runs ray-trace their tiles
(tessera-server --renderer embree) and one more run captures the same frames:
  ray-traced everything  the scene in memory, ray-traced whole (every
                    triangle at its finest): the reference the ray-traced
                    out-of-core images are compared with
while "draw everything" (GL, in memory) stays the speed baseline: every
speed-up is against it.

With --grown-triangles N (the plant only) one more out-of-core run, with the
same options, draws the plant of N triangles (the same site, denser) along
the same frames: its "x default" column is its frame time over the default
out-of-core run's, what a larger model costs on the same path within the
same per-server memory budget.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import wall_bench as wb  # noqa: E402

COLUMNS = [
    ("scene", "scene", 0), ("path", "path", 0), ("setting", "setting", 0), ("frames", "frames", 0),
    ("timed_frames", "timed", 0),
    ("frame_ms_median", "median ms", 1), ("frame_ms_p95", "p95 ms", 1), ("speedup_median", "speed-up med", 1),
    ("speedup_p95", "speed-up p95", 1), ("compared_frames", "compared", 0),
    ("correct_pct_median", "correct % med", 2), ("correct_pct_min", "correct % min", 2),
    ("psnr_db_median", "PSNR dB med", 1), ("stall_frames_pct", "stall %", 2),
    ("triangles_median", "triangles med", 0), ("bytes_demand_mib", "demand MiB", 1),
    ("bytes_prefetch_mib", "prefetch MiB", 1), ("peak_rss_mib_max", "peak RSS MiB", 0),
    ("back_drawn_pct", "back faces drawn %", 1), ("growth_median", "x default", 2),
]
CSV_COLUMNS = ["scene", "path", "path_file", "setting", "server_options", "max_fps", "frames", "timed_frames",
               "frame_ms_median", "frame_ms_p95", "speedup_median", "speedup_p95", "compared_frames",
               "correct_pct_median", "correct_pct_mean", "correct_pct_min", "psnr_db_median", "mean_error_mean",
               "stall_frames_pct", "triangles_median", "bytes_demand_mib", "bytes_prefetch_mib", "resident_max_mib",
               "peak_rss_mib_max", "back_drawn_pct", "coverage_pct_min", "growth_median", "growth_p95", "elapsed_s"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.environ.get("TESSERA_BUILD_DIR", os.path.join(wb.ROOT, "build")))
    ap.add_argument("--out", default=os.path.join(wb.ROOT, "out", "bench_ooc"))
    wb.add_scene_options(ap, 20000000)
    ap.add_argument("--wall", default=os.path.join(wb.ROOT, "config", "wall_2x2.json"))
    ap.add_argument("--paths", default="",
                    help="comma-separated camera paths: the plant's interior and exterior, or .path files "
                         "(default: interior,exterior for the plant, the generated orbit for another scene)")
    ap.add_argument("--path", action="append", default=[], help="one more camera path (repeatable), as --paths")
    ap.add_argument("--rate", type=float, default=10.0, help="path frames per second of path time")
    ap.add_argument("--frames", type=int, default=0, help="frames per path (0: the whole path)")
    ap.add_argument("--compare-frames", type=int, default=12, help="frames captured and compared per path")
    ap.add_argument("--max-fps", type=float, default=0.0,
                    help="frame-rate cap of the prefetch runs (0: half the uncapped out-of-core median rate)")
    ap.add_argument("--plp-budget", type=int, default=400000,
                    help="triangles per tile and frame of the approximate-visibility run, or a point cloud's "
                         "point budget per tile (0: no such run)")
    ap.add_argument("--threshold", type=float, default=0.05,
                    help="a pixel is correct when every channel is within this of the reference (0..1)")
    ap.add_argument("--server-args", action="append", default=[],
                    help="more tessera-server options (repeatable) for every out-of-core run")
    ap.add_argument("--renderer", choices=["gl", "embree"], default="gl",
                    help="tessera-server --renderer of the out-of-core runs; embree adds the ray-traced "
                         "draw-everything reference (default gl)")
    ap.add_argument("--grown-triangles", type=int, default=0,
                    help="the plant only: one more out-of-core run on the plant of this many triangles, its frame "
                         "time against the default run's (0: none)")
    ap.add_argument("--back-faces", choices=["auto", "cull", "draw"],
                    help="tessera-server --back-faces for every run, drawing everything included "
                         "(default: the server's, auto)")
    ap.add_argument("--small", action="store_true",
                    help="the small mode (scripts/bench_ooc.sh --small sets it): --check holds it to its floors")
    ap.add_argument("--check", action="store_true",
                    help="after the run, check that the outputs parse and name the scene; with --small on the small "
                         "mode's plant (plant:300000:1), that its figures clear the floors (check_floors)")
    args = ap.parse_args(argv)

    try:
        tools = wb.Tools(args.build_dir)
        os.makedirs(args.out, exist_ok=True)
        scene = wb.resolve_scene(tools, args)
        if scene.points and args.renderer == "embree":
            raise wb.BenchError("--renderer embree draws triangles; %s holds points (drawn with gl)" % scene.name)
        grown = None
        if args.grown_triangles:
            if not scene.plant:
                raise wb.BenchError("--grown-triangles is for the plant (its generator makes the same site denser)")
            grown = wb.ensure_dataset(tools, args.grown_triangles, args.seed, args.datasets, print)
        given = [p for p in args.paths.split(",") if p] + args.path
        if not given:
            given = ["interior", "exterior"] if scene.plant else [None]
        paths = [wb.resolve_path(tools, scene, p, args.wall, os.path.join(args.out, "paths")) for p in given]
        rows, frame_entries = [], []
        for label, path in paths:
            rows += bench_path(tools, args, scene, label, path, frame_entries, grown)
    except wb.BenchError as e:
        print("bench_ooc: %s" % e, file=sys.stderr)
        return 1

    csv_file = os.path.join(args.out, "ooc.csv")
    rows_per_path = ((5 if args.plp_budget > 0 else 4) + (1 if args.renderer == "embree" else 0) +
                     (1 if args.grown_triangles else 0))
    wb.write_csv(csv_file, CSV_COLUMNS, rows)
    wb.write_frames_csv(os.path.join(args.out, "ooc_frames.csv"), frame_entries)
    print()
    print("Out of core (renderer %s) against drawing everything: %s, %s, rate %g Hz; correct pixel: every channel "
          "within %g" % (args.renderer, scene.description, os.path.basename(args.wall), args.rate, args.threshold))
    with open(os.path.join(args.out, "ooc_table.txt"), "w") as table:
        for out in (sys.stdout, table):
            wb.print_table(COLUMNS, rows, out)
            for line in prefetch_lines(rows):
                out.write(line + "\n")
    print("CSV: %s, per frame: %s" % (csv_file, os.path.join(args.out, "ooc_frames.csv")))
    if args.check:
        tiles, _, _ = wb.wall_tiles(args.wall)
        return check_outputs(args.out, len(paths) * rows_per_path, scene.name,
                             args.small and scene.name == wb.SMALL_SCENE, tiles, args.plp_budget)
    return 0


def bench_path(tools, args, scene, name, path, frame_entries, grown=None):
    dataset = scene.dataset
    frames = args.frames or wb.path_frame_count(path, args.rate)
    compare = wb.evenly_spaced(frames, args.compare_frames)
    both = ["--back-faces", args.back_faces] if args.back_faces else []
    traced = ["--renderer", "embree"] if args.renderer == "embree" else []
    extra = both + traced + " ".join(args.server_args).split()
    base = dict(wall=args.wall, path=path, rate_hz=args.rate, frames=frames)
    out = lambda setting: os.path.join(args.out, name, setting)  # noqa: E731
    print("%s path (%s): %d frames, comparing frames %s" % (name, wb.shown(path), frames,
                                                           ",".join(str(k) for k in compare)))
    # A point dataset's baseline reads the same dataset: it takes the runs'
    # options (the cache and GPU budgets that hold every point).
    everything = wb.run_wall(tools, wb.RunSpec("draw everything", scene=scene.memory_args,
                                               server_args=extra if scene.points else both,
                                               capture_frames=compare, **base),
                             out("everything"))
    coverage = wb.coverage(tools, everything.images.values(), args.threshold, os.path.join(args.out, "blank"))
    reference, traced_vs_gl = everything, None
    if traced:
        reference = wb.run_wall(tools, wb.RunSpec("ray-traced everything", scene=scene.memory_args,
                                                  server_args=both + traced, capture_frames=compare, **base),
                                out("traced_everything"))
        traced_vs_gl = wb.compare_runs(tools, reference, everything, args.threshold)
    ooc = wb.run_wall(tools, wb.RunSpec("out of core", scene=["--dataset", dataset], server_args=extra,
                                        capture_frames=compare, **base), out("ooc"))
    for line in ooc.choices:
        print("    " + line)
    accuracy = wb.compare_runs(tools, ooc, reference, args.threshold)
    grown_run = None
    if grown:
        grown_run = wb.run_wall(tools, wb.RunSpec("grown plant", scene=["--dataset", grown], server_args=extra, **base),
                                out("grown"))
    plp = plp_accuracy = None
    if args.plp_budget > 0:
        budget = (["--point-budget", args.plp_budget] if scene.points else
                  ["--visibility", "approximate", "--triangle-budget", args.plp_budget])
        plp = wb.run_wall(tools, wb.RunSpec("approximate", scene=["--dataset", dataset], server_args=extra + budget,
                                            capture_frames=compare, **base), out("approximate"))
        plp_accuracy = wb.compare_runs(tools, plp, reference, args.threshold)
    ooc_median = wb.median(ooc.timed())
    max_fps = args.max_fps or round(max(0.1, 0.5 * 1000.0 / ooc_median), 1)
    capped = {}
    for prefetch in ("on", "off"):
        capped[prefetch] = wb.run_wall(
            tools, wb.RunSpec("prefetch %s" % prefetch, scene=["--dataset", dataset],
                              server_args=extra + ["--prefetch", prefetch], max_fps=max_fps, **base),
            out("prefetch_" + prefetch))

    ref_time = wb.time_figures(everything)
    rows = []
    settings = [(scene.everything_label(), everything, None)]
    if traced:
        # Its accuracy: against GL drawing everything.
        settings.append(("ray-traced everything (in memory)", reference, traced_vs_gl))
    settings.append(("out of core (default)", ooc, accuracy))
    if grown_run is not None:
        settings.append(("out of core (default), plant of %d" % args.grown_triangles, grown_run, None))
    if plp is not None:
        settings.append((("out of core; point budget %d per tile" if scene.points else
                          "out of core; approximate, %d per tile") % args.plp_budget, plp, plp_accuracy))
    settings += [("out of core; %g fps cap; prefetch on" % max_fps, capped["on"], None),
                 ("out of core; %g fps cap; prefetch off" % max_fps, capped["off"], None)]
    for setting, run, comparisons in settings:
        row = dict(scene=scene.name, path=name, path_file=path, setting=setting, server_options=run.spec.describe(),
                   max_fps=run.spec.max_fps, elapsed_s=run.elapsed_s)
        row.update(wb.time_figures(run))
        if comparisons is not None or run is everything:
            row["speedup_median"] = ref_time["frame_ms_median"] / row["frame_ms_median"]
            row["speedup_p95"] = ref_time["frame_ms_p95"] / row["frame_ms_p95"]
        if comparisons is not None:
            row.update(wb.accuracy_figures(comparisons))
        if run is grown_run:
            ooc_time = wb.time_figures(ooc)
            row["growth_median"] = row["frame_ms_median"] / ooc_time["frame_ms_median"]
            row["growth_p95"] = row["frame_ms_p95"] / ooc_time["frame_ms_p95"]
        if run is everything:
            row["coverage_pct_min"] = min(coverage) if coverage else float("nan")
        rows.append(row)
        frame_entries.append(({"scene": scene.name, "path": name, "setting": setting}, run, comparisons or {}))
    return rows


def prefetch_lines(rows):
    lines = []
    by_path = {}
    for row in rows:
        by_path.setdefault((row["scene"], row["path"]), {})[row["setting"].rsplit(" ", 1)[-1]] = row
    for (scene, name), settings in by_path.items():
        on, off = settings.get("on"), settings.get("off")
        if on is None or off is None:
            continue
        if on["stall_frames_pct"] > 0:
            ratio = "%.1fx fewer" % (off["stall_frames_pct"] / on["stall_frames_pct"])
        else:
            ratio = "none left" if off["stall_frames_pct"] > 0 else "no stalls either way"
        lines.append("%s, %s: stall frames %.2f%% with prefetching, %.2f%% without (%s)" %
                     (scene, name, on["stall_frames_pct"], off["stall_frames_pct"], ratio))
    return lines


def check_outputs(out_dir, expected_rows, scene_name, floors, tiles, plp_budget):
    """The outputs exist, parse and name the scene on every row; with
    `floors` (the small mode on the plant), the figures clear check_floors."""
    import csv
    problems = []
    try:
        with open(os.path.join(out_dir, "ooc.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        if len(rows) != expected_rows:
            problems.append("ooc.csv has %d rows, expected %d" % (len(rows), expected_rows))
        for row in rows:
            if row["scene"] != scene_name:
                problems.append("ooc.csv row %r names scene %r, not %r" % (row["setting"], row["scene"], scene_name))
            for key in ("frame_ms_median", "frame_ms_p95", "stall_frames_pct"):
                float(row[key])
            if row["setting"].startswith("out of core (default)") or "approximate" in row["setting"] or \
                    "point budget" in row["setting"]:
                float(row["speedup_median"])
                if not 0.0 <= float(row["correct_pct_median"]) <= 100.0:
                    problems.append("correct_pct_median out of range: %s" % row["correct_pct_median"])
        with open(os.path.join(out_dir, "ooc_frames.csv"), newline="") as f:
            frame_rows = list(csv.DictReader(f))
        if not frame_rows:
            problems.append("ooc_frames.csv has no rows")
        if any(r["scene"] != scene_name for r in frame_rows):
            problems.append("ooc_frames.csv has rows of another scene than %s" % scene_name)
        with open(os.path.join(out_dir, "ooc_table.txt")) as f:
            table = f.read()
        if not table or scene_name not in table:
            problems.append("ooc_table.txt is empty or does not name %s" % scene_name)
        if floors:
            problems += check_floors(rows, frame_rows, tiles, plp_budget)
    except (OSError, KeyError, ValueError) as e:
        problems.append(str(e))
    for p in problems:
        print("check: " + p, file=sys.stderr)
    print("check: outputs %s" % ("parse and clear the floors" if not problems and floors else
                                 "parse" if not problems else "FAILED"))
    return 1 if problems else 0


# The small mode's floors (bench_ooc.sh --small: the 300k plant, 20 frames of
# each path on 2x2 tiles of 320x256, 4 compared). Measured before they were
# set, in three runs that gave the same image figures and triangle counts
# (two before and one after the shared normal rule): the draw-everything frames
# cover 34.0% (interior) and 45.2% (exterior) of the wall at least; the
# defaults' correct pixels 99.96% at least on both paths; approximate
# visibility at 20000 a tile 88.3% (interior) and 69.1% (exterior) median,
# 73394 and 77342 triangles a frame (median; 74563 and 78925 at most) of
# the 80000 the budget allows; prefetching read 0.26 MiB ahead at least.
COVERAGE_FLOOR_PCT = 20.0           # a camera looking away, or a baseline drawing nothing: 0%
DEFAULT_CORRECT_FLOOR_PCT = 99.5    # unlit or missing geometry: 59% of pixels wrong on a mesh without normals
# Approximate visibility that draws nothing scores the background's share:
# 59.6% (interior) and 51.9% (exterior) median, measured with its run
# looking away from the plant. At budgets under what the coarsest levels in
# view need (1000 a tile) the server draws those anyway (58512 and 65873
# triangles, 84.0% and 66.1% correct): the budget bound below holds for the
# small mode's 20000, not for every budget.
APPROXIMATE_CORRECT_FLOOR_PCT = {"interior": 75.0, "exterior": 60.0}
APPROXIMATE_CORRECT_CEILING_PCT = 99.5  # it draws 9% of the wanted triangles: a comparison that finds
                                        # nothing wrong compares something with itself


def check_floors(rows, frame_rows, tiles, plp_budget):
    """The small mode's floors, per path; returns the misses."""
    floors = wb.Floors()
    for name in sorted({r["path"] for r in rows}):
        by_setting = {r["setting"]: r for r in rows if r["path"] == name}
        everything = by_setting["draw everything (in memory)"]
        floors.at_least("%s: draw-everything frames' coverage %% min" % name,
                        wb.figure(everything, "coverage_pct_min"), COVERAGE_FLOOR_PCT)
        default = by_setting["out of core (default)"]
        floors.at_least("%s: out of core (default) correct %% min" % name,
                        wb.figure(default, "correct_pct_min"), DEFAULT_CORRECT_FLOOR_PCT)
        approximate = [s for s in by_setting if "approximate" in s]
        if plp_budget > 0 and approximate:
            row = by_setting[approximate[0]]
            correct = wb.figure(row, "correct_pct_median")
            floors.at_least("%s: approximate correct %% median" % name, correct,
                            APPROXIMATE_CORRECT_FLOOR_PCT.get(name, 0.0))
            floors.at_most("%s: approximate correct %% median" % name, correct, APPROXIMATE_CORRECT_CEILING_PCT)
            most = max(int(r["triangles"]) for r in frame_rows
                       if r["path"] == name and r["setting"] == approximate[0])
            floors.at_most("%s: approximate triangles a frame, max over frames (tiles x budget)" % name, most,
                           tiles * plp_budget)
        on = [r for s, r in by_setting.items() if s.endswith("prefetch on")]
        off = [r for s, r in by_setting.items() if s.endswith("prefetch off")]
        if on and off:
            # Bytes, not stalls: the small mode stalls on no frame either way.
            floors.at_least("%s: prefetch on: MiB read ahead" % name, wb.figure(on[0], "bytes_prefetch_mib"), 0.01)
            floors.at_most("%s: prefetch off: MiB read ahead" % name, wb.figure(off[0], "bytes_prefetch_mib"), 0.0)
    return floors.missed


if __name__ == "__main__":
    sys.exit(main())
