#!/usr/bin/env python3
"""Image error against frame time; run by scripts/bench_quality.sh, which
documents the options.

On one scene (the generated plant, or a mesh file given with --mesh) and
camera path: a reference run drawn conservatively at the finest level
(--visibility conservative --lod off, waiting for every wanted node), the
in-memory draw-everything path of the same triangles (the baseline of the
speed-up; its images are compared with the reference's too, so the
reference is checked against an independent renderer's), and
one run per quality setting (triangle budget, screen-space error threshold,
approximate against conservative visibility, LOD on or off). A point
cloud (--points, or --dataset of a point dataset) has no in-memory path: its
baseline draws every point at the finest level out of core, waiting for each
level, and its settings are error thresholds and point budgets. Every run
captures the same frames; each setting's images are compared with the
reference's. Output: quality.csv (one row per setting), quality_frames.csv
(one row per frame and setting), a table, and quality.png (error against
median frame time, one point per setting, the Pareto front drawn). With
--rest-stops N, one more run of the defaults in which the camera rests at N
of the compared frames (tessera-client --rest-at, --rest-s): the time from
each stop to the wall's exact image, and that image against the reference
(quality_rest.csv, quality_rest.txt).
"""

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import wall_bench as wb  # noqa: E402

COLUMNS = [
    ("scene", "scene", 0), ("setting", "setting", 0), ("timed_frames", "timed", 0), ("frame_ms_median", "median ms", 1),
    ("frame_ms_p95", "p95 ms", 1), ("speedup_median", "speed-up", 1), ("compared_frames", "compared", 0),
    ("correct_pct_median", "correct % med", 2), ("correct_pct_mean", "correct % mean", 2),
    ("correct_pct_min", "correct % min", 2), ("psnr_db_median", "PSNR dB med", 1), ("mean_error_mean", "mean err", 4),
    ("stall_frames_pct", "stall %", 1), ("triangles_median", "triangles med", 0),
]
CSV_COLUMNS = ["scene", "path", "path_file", "setting", "server_options", "frames", "timed_frames",
               "frame_ms_median", "frame_ms_p95", "speedup_median", "speedup_p95", "compared_frames",
               "correct_pct_median", "correct_pct_mean", "correct_pct_min", "psnr_db_median", "mean_error_mean",
               "stall_frames_pct", "triangles_median", "bytes_demand_mib", "bytes_prefetch_mib", "resident_max_mib",
               "peak_rss_mib_max", "coverage_pct_min", "lod_px_median", "elapsed_s"]

REFERENCE = ["--visibility", "conservative", "--lod", "off"]
TARGET_COLUMNS = [("target_fps", "target fps", 2), ("target_ms", "target ms", 1), ("frame_ms_median", "median ms", 1),
                  ("time_ratio", "median / target", 2), ("frame_ms_p95", "p95 ms", 1),
                  ("lod_px_median", "LOD px med", 2), ("correct_pct_median", "correct % med", 2),
                  ("correct_pct_min", "correct % min", 2), ("triangles_median", "triangles med", 0),
                  ("stall_frames_pct", "stall %", 1)]
REST_COLUMNS = [("frame", "stop frame", 0), ("exact_after_s", "exact after s", 2), ("rest_frames", "rest frames", 0),
                ("correct_pct", "exact image correct %", 3), ("psnr_db", "PSNR dB", 1)]


def settings(total_triangles, tiles, small, points=False):
    """(label, tessera-server options) of the sweep. Triangle (point)
    budgets are per tile and frame, as shares of the dataset's triangles
    (points) per tile."""
    per_tile = total_triangles / float(tiles)

    def budget(share):
        return max(1000, int(round(per_tile * share)))

    if points:
        out = [("default (auto)", [])]
        for px in ((2,) if small else (1, 2, 4, 8)):
            out.append(("LOD on; %g px" % px, ["--lod", "on", "--error-px", px]))
        for share in ((0.2,) if small else (0.05, 0.1, 0.2)):
            out.append(("LOD on; 1 px; point budget %d" % budget(share),
                        ["--lod", "on", "--error-px", "1", "--point-budget", budget(share)]))
        return out
    if small:
        return [
            ("default (auto)", []),
            ("conservative; LOD on; 2 px", ["--visibility", "conservative", "--lod", "on", "--error-px", "2"]),
            ("approximate; budget %d" % budget(0.5),
             ["--visibility", "approximate", "--triangle-budget", budget(0.5)]),
            ("conservative; LOD off", ["--visibility", "conservative", "--lod", "off"]),
        ]
    out = [("default (auto)", [])]
    for px in (0.5, 1, 2, 4, 8):
        out.append(("conservative; LOD on; %g px" % px,
                    ["--visibility", "conservative", "--lod", "on", "--error-px", px]))
    for share in (0.005, 0.01, 0.02, 0.05, 0.1):
        out.append(("approximate; budget %d" % budget(share),
                    ["--visibility", "approximate", "--triangle-budget", budget(share)]))
    out.append(("approximate; LOD off; budget %d" % budget(0.02),
                ["--visibility", "approximate", "--lod", "off", "--triangle-budget", budget(0.02)]))
    out.append(("conservative; LOD off", ["--visibility", "conservative", "--lod", "off"]))
    out.append(("frustum only; LOD on; 1 px", ["--visibility", "frustum", "--lod", "on", "--error-px", "1"]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.environ.get("TESSERA_BUILD_DIR", os.path.join(wb.ROOT, "build")))
    ap.add_argument("--out", default=os.path.join(wb.ROOT, "out", "bench_quality"))
    wb.add_scene_options(ap, 20000000)
    ap.add_argument("--wall", default=os.path.join(wb.ROOT, "config", "wall_2x2.json"))
    ap.add_argument("--path", help="the plant's interior (its default) or exterior, or a .path file (default for "
                                   "another scene: its generated orbit)")
    ap.add_argument("--rate", type=float, default=10.0)
    ap.add_argument("--frames", type=int, default=0, help="frames of the path (0: all of it)")
    ap.add_argument("--compare-every", type=int, default=4,
                    help="capture and compare every K-th frame (the others are timed)")
    ap.add_argument("--threshold", type=float, default=0.05)
    ap.add_argument("--reference-wait-ms", type=float, default=600000.0,
                    help="--fetch-wait-ms of the reference run: it draws every wanted node")
    ap.add_argument("--server-args", action="append", default=[],
                    help="more tessera-server options (repeatable) for every setting")
    ap.add_argument("--small", action="store_true",
                    help="four settings only; --check then holds the plant's figures to the small mode's floors")
    ap.add_argument("--no-baseline", action="store_true", help="skip the in-memory draw-everything run")
    ap.add_argument("--rest-stops", type=int,
                    help="one more run of the defaults in which the camera rests at this many of the compared "
                         "frames, up to --rest-s each: the time to the exact image (0: no such run; default 4, "
                         "with --small 1)")
    ap.add_argument("--rest-s", type=float, default=30.0, help="the longest a rest waits for the exact image")
    ap.add_argument("--targets", default="",
                    help="comma-separated frame rates: one more setting each, the defaults with --target-fps F "
                         "(quality_targets.txt and quality_targets.png: frame time and error against the target)")
    ap.add_argument("--no-sweep", action="store_true",
                    help="leave out the sweep of settings: the reference, the --targets settings and the resting "
                         "run only (and the draw-everything run unless --no-baseline)")
    ap.add_argument("--check", action="store_true",
                    help="after the run, check that the outputs parse and name the scene; with --small on the small "
                         "mode's plant (plant:300000:1), that its figures clear the floors (check_floors)")
    args = ap.parse_args(argv)
    if args.rest_stops is None:
        args.rest_stops = 1 if args.small else 4

    try:
        tools = wb.Tools(args.build_dir)
        os.makedirs(args.out, exist_ok=True)
        scene = wb.resolve_scene(tools, args, baseline=not args.no_baseline)
        label, path = wb.resolve_path(tools, scene, args.path, args.wall, os.path.join(args.out, "paths"))
        rows, frame_entries, rest_rows = sweep(tools, args, scene, label, path)
    except wb.BenchError as e:
        print("bench_quality: %s" % e, file=sys.stderr)
        return 1

    if rest_rows:
        rest_title = ("Refinement while the camera rests: %s, %s, %s path; the defaults, the camera resting at %d "
                      "frames; time from the stop's camera to the exact image, which is compared with the reference"
                      % (scene.description, os.path.basename(args.wall), label, len(rest_rows)))
        wb.write_csv(os.path.join(args.out, "quality_rest.csv"), [c[0] for c in REST_COLUMNS], rest_rows)
        wb.write_table(os.path.join(args.out, "quality_rest.txt"), rest_title, REST_COLUMNS, rest_rows)
    if not rows:
        return 0
    csv_file = os.path.join(args.out, "quality.csv")
    wb.write_csv(csv_file, CSV_COLUMNS, rows)
    targets = target_rows(rows)
    if targets:
        target_title = ("Frame-rate targets: %s, %s, %s path; the defaults with --target-fps; error against the "
                        "reference (every channel within %g)" % (scene.description, os.path.basename(args.wall),
                                                                 label, args.threshold))
        wb.write_table(os.path.join(args.out, "quality_targets.txt"), target_title, TARGET_COLUMNS, targets)
        drawn = plot_targets(targets, os.path.join(args.out, "quality_targets.png"), target_title)
        if not drawn:
            print("quality_targets.png not drawn: %s" % drawn.reason)
    wb.write_frames_csv(os.path.join(args.out, "quality_frames.csv"), frame_entries)
    title = ("Image error against frame time: %s, %s, %s path, %d frames; reference: conservative, finest level; "
             "correct pixel: every channel within %g"
             % (scene.description, os.path.basename(args.wall), label, rows[0]["frames"], args.threshold))
    wb.write_table(os.path.join(args.out, "quality_table.txt"), title, COLUMNS, rows)
    plot = os.path.join(args.out, "quality.png")
    plotted = plot_quality(csv_file, plot, title)
    print("CSV: %s, per frame: %s, plot: %s" % (csv_file, os.path.join(args.out, "quality_frames.csv"),
                                                plot if plotted else "not drawn (" + plotted.reason + ")"))
    if args.check:
        tiles, _, _ = wb.wall_tiles(args.wall)
        return check_outputs(args.out, len(rows), bool(plotted), scene.name, not args.no_baseline,
                             args.small and scene.name == wb.SMALL_SCENE, tiles)
    return 0


def sweep(tools, args, scene, label, path):
    dataset = scene.dataset
    tiles, _, _ = wb.wall_tiles(args.wall)
    frames = args.frames or wb.path_frame_count(path, args.rate)
    compare = list(range(0, frames, max(1, args.compare_every)))
    if frames - 1 not in compare:
        compare.append(frames - 1)
    extra = " ".join(args.server_args).split()
    base = dict(wall=args.wall, path=path, rate_hz=args.rate, frames=frames, capture_frames=compare)
    print("%s path (%s): %d frames, %d compared (every %d-th)" % (label, wb.shown(path), frames,
                                                                len(compare), args.compare_every))
    reference = wb.run_wall(tools, wb.RunSpec(
        "reference", scene=["--dataset", dataset],
        server_args=extra + REFERENCE + ["--fetch-wait-ms", "%g" % args.reference_wait_ms], **base),
        os.path.join(args.out, "runs", "reference"))
    runs = [("reference (conservative; finest level)", reference)]
    rest_rows = rest(tools, args, dataset, extra, base, compare, reference) if args.rest_stops > 0 else []
    chosen = [] if args.no_sweep else settings(scene.triangles, tiles, args.small, scene.points)
    chosen += [("target %g fps" % fps, ["--target-fps", fps]) for fps in target_rates(args.targets)]
    if not chosen:
        return [], [], rest_rows
    if not args.no_baseline:
        # A point dataset's baseline reads the same dataset: it takes the
        # runs' options (the cache and GPU budgets that hold every point).
        runs.append((scene.everything_label(), wb.run_wall(
            tools, wb.RunSpec("draw everything", scene=scene.memory_args, server_args=extra if scene.points else [],
                              **base),
            os.path.join(args.out, "runs", "everything"))))
    for n, (setting, options) in enumerate(chosen):
        runs.append((setting, wb.run_wall(tools, wb.RunSpec(setting, scene=["--dataset", dataset],
                                                            server_args=extra + [str(o) for o in options], **base),
                                          os.path.join(args.out, "runs", "setting%02d" % n))))
    covered = wb.coverage(tools, [reference.images[k] for k in sorted(reference.images)], args.threshold,
                          os.path.join(args.out, "blank"))
    baseline = dict(runs).get(scene.everything_label())
    base_median = wb.median(baseline.timed()) if baseline else float("nan")
    base_p95 = wb.percentile(baseline.timed(), 95) if baseline else float("nan")
    rows, frame_entries = [], []
    for setting, run in runs:
        comparisons = wb.compare_runs(tools, run, reference, args.threshold)
        row = dict(scene=scene.name, path=label, path_file=path, setting=setting, server_options=run.spec.describe(),
                   elapsed_s=run.elapsed_s)
        row.update(wb.time_figures(run))
        row.update(wb.accuracy_figures(comparisons))
        row["speedup_median"] = base_median / row["frame_ms_median"]
        row["speedup_p95"] = base_p95 / row["frame_ms_p95"]
        if run is reference:
            row["coverage_pct_min"] = min(covered) if covered else float("nan")
        with open(os.path.join(run.out_dir, "summary.json")) as f:
            row["lod_px_median"] = json.load(f).get("lod_px_median", float("nan"))
        rows.append(row)
        frame_entries.append(({"scene": scene.name, "path": label, "setting": setting}, run, comparisons))
    return rows, frame_entries, rest_rows


def target_rates(text):
    """The frame rates of --targets."""
    try:
        rates = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise wb.BenchError("--targets %r: comma-separated frame rates, e.g. 1,2,4" % text)
    if any(r <= 0 for r in rates):
        raise wb.BenchError("--targets %r: every frame rate must be above 0" % text)
    return rates


def target_rows(rows):
    """The --targets settings' rows with the frame time they were held to."""
    out = []
    for row in rows:
        if row["setting"].startswith("target "):
            fps = float(row["setting"].split()[1])
            target_ms = 1000.0 / fps
            out.append(dict(row, target_fps=fps, target_ms=target_ms,
                            time_ratio=row["frame_ms_median"] / target_ms))
    return out


def plot_targets(rows, png, title):
    """quality_targets.png: per target, the median frame time against the
    target's, and the share of incorrect pixels. True, or a false value
    whose .reason says why nothing was drawn."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return wb.NotPlotted("python3-matplotlib is not installed; scripts/setup.sh installs it")
    fps = [r["target_fps"] for r in rows]
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5))
    left.plot(fps, [r["frame_ms_median"] for r in rows], "o-", label="median frame time")
    left.plot(fps, [r["target_ms"] for r in rows], "k--", lw=1, label="the target's frame time")
    left.fill_between(fps, [0.85 * r["target_ms"] for r in rows], [1.15 * r["target_ms"] for r in rows],
                      color="gray", alpha=0.2, label="within 15%")
    left.set_xscale("log")
    left.set_yscale("log")
    left.set_xlabel("target (frames per second)")
    left.set_ylabel("frame time (ms)")
    left.legend(fontsize=8)
    left.grid(True, which="both", alpha=0.3)
    right.plot(fps, [100.0 - r["correct_pct_median"] for r in rows], "o-", label="median frame")
    right.plot(fps, [100.0 - r["correct_pct_min"] for r in rows], "s--", label="worst frame")
    right.set_xscale("log")
    right.set_xlabel("target (frames per second)")
    right.set_ylabel("incorrect pixels against the reference (%)")
    right.legend(fontsize=8)
    right.grid(True, which="both", alpha=0.3)
    return save_figure(plt, fig, title, png)


def save_figure(plt, fig, title, png):
    """Titles `fig`, writes it to `png` and closes it; True."""
    fig.suptitle(title, fontsize=9, wrap=True)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return True


def rest(tools, args, dataset, extra, base, compare, reference):
    """The defaults along the path, the camera resting at args.rest_stops of
    the compared frames: per stop, the time from its camera to the wall's
    exact image (the client's summary), the frames drawn at rest, and the
    exact image against the reference's frame."""
    stops = [compare[i] for i in wb.evenly_spaced(len(compare), args.rest_stops, skip=1)]
    spec = dict(base, capture_frames=stops)
    run = wb.run_wall(tools, wb.RunSpec(
        "default (auto), resting", scene=["--dataset", dataset], server_args=extra,
        client_args=["--rest-s", "%g" % args.rest_s, "--rest-at", ",".join(map(str, stops))],
        timeout_s=120 + 30.0 * base["frames"] + (args.rest_s + 10) * len(stops), **spec),
        os.path.join(args.out, "runs", "resting"))
    with open(os.path.join(run.out_dir, "summary.json")) as f:
        rests = json.load(f)["rests"]
    # Frames drawn at rest, per camera.
    rest_frames = {}
    with open(os.path.join(run.out_dir, "stats.csv"), newline="") as f:
        for row in csv.DictReader(f):
            if wb.drawn_at_rest(row):
                rest_frames.setdefault(int(row["seq"]), set()).add(int(row["frame"]))
    rows, pairs = [], []
    for r in rests:
        row = dict(frame=r["frame"], exact_after_s=r["exact_after_s"], rest_frames=len(rest_frames.get(r["seq"], ())))
        exact = os.path.join(run.out_dir, "capture", "wall_seq%06d_exact.png" % r["seq"])
        if r["exact_after_s"] is not None:
            # A stop whose moving frame was exact already drew no rest frame and wrote no _exact image.
            pairs.append((exact if os.path.exists(exact) else run.images[r["frame"]], reference.images[r["frame"]]))
        rows.append(row)
    figures = iter(wb.compare_images(tools, pairs, args.threshold))
    for row in rows:
        if row["exact_after_s"] is not None:
            compared = next(figures)
            row["correct_pct"], row["psnr_db"] = compared["correct_pct"], compared["psnr_db"]
    times = [r["exact_after_s"] for r in rows if r["exact_after_s"] is not None]
    print("at rest: %d of %d stops exact within %g s; time to the exact image median %s s, max %s s" %
          (len(times), len(rows), args.rest_s, wb.fmt(wb.median(times), 2) if times else "-",
           wb.fmt(max(times), 2) if times else "-"))
    return rows


def pareto(points):
    """Indices of the points no other point beats in both time (lower) and
    accuracy (higher)."""
    front = []
    for i, (t, a) in enumerate(points):
        if not any((t2 <= t and a2 >= a) and (t2 < t or a2 > a) for j, (t2, a2) in enumerate(points) if j != i):
            front.append(i)
    return sorted(front, key=lambda i: points[i][0])


def plot_quality(csv_file, png, title):
    """Draws quality.png from quality.csv with matplotlib, else gnuplot: per
    setting, the mean share of incorrect pixels and the mean error over the
    compared frames against the median frame time; the reference is a
    vertical line (its error is zero by definition). Returns True, or a false
    value whose .reason says why nothing was drawn."""
    with open(csv_file, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["frame_ms_median"] and r["correct_pct_mean"]]
    reference = [r for r in rows if r["setting"].startswith("reference")]
    rows = [r for r in rows if not r["setting"].startswith("reference")]
    if not rows:
        return wb.NotPlotted("no setting has both a frame time and an image error")
    labels = [r["setting"] for r in rows]
    times = [float(r["frame_ms_median"]) for r in rows]
    wrong = [100.0 - float(r["correct_pct_mean"]) for r in rows]
    errors = [float(r["mean_error_mean"]) for r in rows]
    ref_ms = float(reference[0]["frame_ms_median"]) if reference else None
    front = pareto(list(zip(times, [-w for w in wrong])))

    def floor(values):  # log axes: exact frames sit on a floor a decade under the least error
        positive = [v for v in values if v > 0]
        low = min(positive) / 10.0 if positive else 1e-4
        return [max(v, low) for v in values], low

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        plt = None
    if plt is not None:
        fig, axes = plt.subplots(1, 2, figsize=(14, 6.5))
        panels = ((axes[0], wrong, "incorrect pixels, mean over compared frames (%)"),
                  (axes[1], errors, "mean error per pixel and channel, mean over frames (0..1)"))
        for ax, values, ylabel in panels:
            shown, low = floor(values)
            placed = []
            for i, (t, v, label) in enumerate(zip(times, shown, labels)):
                marker = "s" if label.startswith("draw everything") else "o"
                ax.scatter([t], [v], marker=marker, color="tab:red" if i in front else "tab:blue", zorder=3)
                # Labels of points that (nearly) coincide are stacked, not drawn over each other.
                near = sum(1 for (t2, v2) in placed if abs(t2 / t - 1) < 0.25 and abs(v2 / v - 1) < 0.25)
                placed.append((t, v))
                ax.annotate(label, (t, v), textcoords="offset points", xytext=(5, 4 - 10 * near), fontsize=7)
            if values is wrong:
                ax.plot([times[i] for i in front], [shown[i] for i in front], color="tab:red", lw=1,
                        label="Pareto front (time against incorrect pixels)")
            if ref_ms is not None:
                ax.axvline(ref_ms, color="gray", ls="--", lw=1, label="reference's median frame time")
            ax.axhline(low, color="gray", ls=":", lw=0.8)
            ax.legend(loc="upper right", fontsize=8)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("median frame time (ms, log scale)")
            ax.set_ylabel(ylabel + "; dotted: no error")
            ax.grid(True, which="both", alpha=0.3)
        return save_figure(plt, fig, title, png)
    gnuplot = shutil.which("gnuplot")
    if gnuplot is None:
        return wb.NotPlotted("neither python3-matplotlib nor gnuplot is installed; scripts/setup.sh installs them")
    data = png + ".dat"
    shown, _ = floor(wrong)
    with open(data, "w") as f:
        for i, (t, w, label) in enumerate(zip(times, shown, labels)):
            f.write('%g %g %d "%s"\n' % (t, w, 1 if i in front else 0, label.replace('"', "'")))
    script = "\n".join([
        "set terminal pngcairo size 1100,700 font ',9'",
        "set output '%s'" % png,
        "set title '%s' noenhanced" % title.replace("'", ""),
        "set logscale xy", "set grid",
        "set xlabel 'median frame time (ms)'", "set ylabel 'incorrect pixels, mean over compared frames (%)'",
        "plot '%s' using 1:2 with points pt 7 title 'setting', "
        "'' using 1:2:4 with labels offset 1,0.5 left noenhanced notitle, "
        "'' using 1:($3 > 0 ? $2 : 1/0) with linespoints lc rgb 'red' title 'Pareto front'" % data,
    ])
    proc = subprocess.run([gnuplot], input=script, text=True, capture_output=True)
    if proc.returncode != 0 or not os.path.exists(png):
        return wb.NotPlotted("gnuplot failed: " + proc.stderr.strip())
    return True


def check_outputs(out_dir, settings_count, plotted, scene_name, baseline, floors, tiles):
    """The outputs exist, parse and name the scene on every row (the
    draw-everything row among them when `baseline`); with `floors` (the small
    mode on the plant), the figures clear check_floors; on any scene the
    reference's frames show it (COVERAGE_FLOOR_PCT)."""
    problems = []
    try:
        with open(os.path.join(out_dir, "quality.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        if len(rows) != settings_count or not rows:
            problems.append("quality.csv has %d rows, expected %d" % (len(rows), settings_count))
        for row in rows:
            if row["scene"] != scene_name:
                problems.append("quality.csv row %r names scene %r, not %r" % (row["setting"], row["scene"],
                                                                               scene_name))
            for key in ("frame_ms_median", "frame_ms_p95", "correct_pct_median", "correct_pct_min",
                        "mean_error_mean", "stall_frames_pct"):
                float(row[key])
            if not 0.0 <= float(row["correct_pct_min"]) <= float(row["correct_pct_median"]) <= 100.0:
                problems.append("%s: correct %% out of order: min %s, median %s" %
                                (row["setting"], row["correct_pct_min"], row["correct_pct_median"]))
        if rows and float(rows[0]["correct_pct_min"]) != 100.0:
            problems.append("the reference compared with itself is not 100% correct")
        if baseline and not any(r["setting"] in ("draw everything (in memory)", "draw every point (finest level)")
                                for r in rows):
            problems.append("quality.csv has no draw-everything row")
        with open(os.path.join(out_dir, "quality_frames.csv"), newline="") as f:
            frame_rows = list(csv.DictReader(f))
        if not frame_rows:
            problems.append("quality_frames.csv has no rows")
        if any(r["scene"] != scene_name for r in frame_rows):
            problems.append("quality_frames.csv has rows of another scene than %s" % scene_name)
        with open(os.path.join(out_dir, "quality_table.txt")) as f:
            if scene_name not in f.read():
                problems.append("quality_table.txt does not name %s" % scene_name)
        png = os.path.join(out_dir, "quality.png")
        if plotted:
            with open(png, "rb") as f:
                if f.read(8) != b"\x89PNG\r\n\x1a\n":
                    problems.append("quality.png is not a PNG")
        else:
            print("check: no plot to check (no plotting package installed)")
        coverage_floor = wb.Floors()
        coverage_floor.at_least("reference frames' coverage % min", wb.figure(rows[0], "coverage_pct_min"),
                                COVERAGE_FLOOR_PCT)
        problems += coverage_floor.missed
        if floors:
            problems += check_floors(rows, frame_rows, tiles, baseline)
    except (OSError, KeyError, ValueError, IndexError) as e:
        problems.append(str(e))
    for p in problems:
        print("check: " + p, file=sys.stderr)
    print("check: outputs %s" % ("parse and clear the floors" if not problems and floors else
                                 "parse" if not problems else "FAILED"))
    return 1 if problems else 0


# Any scene: the reference's compared frames show it on at least this share
# of the wall's pixels (pixels further than the threshold from the
# background). A camera that looks away, a path of another scene (the
# plant's paths never see a model at the origin) or servers that draw
# nothing give 0%; every comparison of two empty walls says 100% correct.
# Measured: the plant's interior walk 34.0%, spot.obj's generated orbit 12.7%.
COVERAGE_FLOOR_PCT = 5.0

# The small mode's floors (bench_quality.sh --small: the 300k plant, 20
# frames of the interior walk on 2x2 tiles of 320x256, every 2nd compared,
# 11 frames). Measured before they were set, correct pixels against the
# reference (three runs, the same figures each time): drawing everything in memory 99.95%
# min; the defaults 100.00% min; conservative, LOD on, 2 px 99.90% min;
# conservative, LOD off 100.00% min; approximate with a budget of 37500 a
# tile 95.72% mean (93.46% min) with 146795 triangles a frame at most of the
# 150000 the budget allows.
CORRECT_MIN_FLOOR_PCT = {
    # The only renderer independent of the dataset: unlit datasets (59% of
    # pixels wrong on a mesh without normals), missing nodes, a baseline of
    # other triangles (another seed or size) all miss it.
    "draw everything (in memory)": 99.5,
    "default (auto)": 99.5,
    "conservative; LOD on; 2 px": 99.0,
    "conservative; LOD off": 99.5,
}
APPROXIMATE_MEAN_FLOOR_PCT = 85.0     # drawing nothing: 100 - coverage, 52-66% on these frames;
                                      # a budget of 1000 a tile: 82.4%
APPROXIMATE_MEAN_CEILING_PCT = 99.5   # it draws 17% of the wanted triangles: no pixel wrong means
                                      # something was compared with itself


def check_floors(rows, frame_rows, tiles, baseline):
    """The small mode's floors on the plant (the draw-everything one only
    with the baseline); returns the misses."""
    floors = wb.Floors()
    by_setting = {r["setting"]: r for r in rows}
    for setting, floor in CORRECT_MIN_FLOOR_PCT.items():
        if setting.startswith("draw everything") and not baseline:
            continue
        floors.at_least("%s: correct %% min" % setting, wb.figure(by_setting.get(setting, {}), "correct_pct_min"),
                        floor)
    approximate = [s for s in by_setting if s.startswith("approximate; budget ")]
    if not approximate:
        floors.at_least("approximate settings in the sweep", 0, 1)
    for setting in approximate:
        correct = wb.figure(by_setting[setting], "correct_pct_mean")
        floors.at_least("%s: correct %% mean" % setting, correct, APPROXIMATE_MEAN_FLOOR_PCT)
        floors.at_most("%s: correct %% mean" % setting, correct, APPROXIMATE_MEAN_CEILING_PCT)
        budget = int(setting.rsplit(" ", 1)[-1])
        most = max(int(r["triangles"]) for r in frame_rows if r["setting"] == setting)
        floors.at_most("%s: triangles a frame, max over frames (tiles x budget)" % setting, most, tiles * budget)
    return floors.missed


if __name__ == "__main__":
    sys.exit(main())
