#!/usr/bin/python3
"""Merges paraview_points.py's per-mode JSON files into one table.

    /usr/bin/python3 bench/peer/peer_table.py out/peer/10M_2560x2048/paraview_*.json \
        --json out/peer/10M_2560x2048/peer.json --text out/peer/10M_2560x2048/peer_table.txt

Prints the table (one row per file: points, mode, view size, read and
convert seconds, first-frame and median-frame milliseconds, frames drawn,
peak resident MiB of the pvbatch process, the share of the last image's
pixels not background, the cells drawn: poly-vertex, or none with
--no-convert), and the ParaView version, the OpenGL renderer and
the machine's load they were measured with. paraview_points.py prints the same
table for the modes of its own run. Plain Python; it needs no ParaView.
"""

import argparse
import json
import sys


def format_table(results):
    """The rows of results (paraview_points.py's dicts) as aligned text."""
    lines = [f"{'points':>12} {'mode':<15} {'size':>10} {'read s':>8} {'convert s':>9} "
             f"{'first ms':>10} {'median ms':>10} {'frames':>6} {'peak MiB':>9} {'covered':>8} cells"]
    for r in results:
        med = r.get("median_frame_ms")
        size = f"{r['size'][0]}x{r['size'][1]}"
        share = r.get("covered_share")
        covered = f"{100.0 * share:.1f}%" if share is not None else "?"
        median = f"{med:.1f}" if med is not None else "-"  # one frame drawn: no median
        # ConvertToPointCloud's poly-vertex cell, or the reader's output as it is.
        cells = "none" if r.get("converted") is False else "poly-vertex"
        lines.append(f"{r['points']:>12d} {r['settings']['representation']:<15} {size:>10} "
                     f"{r['read_s']:>8.2f} {r['convert_s']:>9.2f} {r['first_frame_ms']:>10.1f} "
                     f"{median:>10} {r['frames']:>6d} {r['peak_rss_mib']:>9.0f} {covered:>8} {cells}")
    return "\n".join(lines)


def describe(results):
    """A line naming the ParaView build and the OpenGL renderer of results."""
    seen = []
    for r in results:
        gl = r.get("opengl", {})
        line = (f"{r.get('paraview', '?')}; OpenGL renderer: {gl.get('renderer', '?')}, "
                f"{gl.get('version', '?')}; LP_NUM_THREADS={r.get('lp_num_threads') or 'unset'}, "
                f"{r.get('cpus', '?')} CPUs")
        if line not in seen:
            seen.append(line)
    return "\n".join(seen)


def main(argv=None):
    ap = argparse.ArgumentParser(description="Merge paraview_points.py JSON files into one table.")
    ap.add_argument("files", nargs="+", help="paraview_<mode>.json files")
    ap.add_argument("--json", help="write the merged figures here")
    ap.add_argument("--text", help="write the table here")
    args = ap.parse_args(argv)
    results = []
    for path in args.files:
        with open(path) as f:
            results.append(json.load(f))
    table = format_table(results)
    about = describe(results)
    loads = [f"{r['settings']['representation']} {r['loadavg_before'][0]:.1f} -> {r['loadavg_after'][0]:.1f}"
             for r in results if r.get("loadavg_before") and r.get("loadavg_after")]
    if loads:
        about += "\nload average (1 min) before -> after: " + ", ".join(loads)
    print(table)
    print(about)
    if args.text:
        with open(args.text, "w") as f:
            f.write(table + "\n" + about + "\n")
    if args.json:
        summary = [{k: r.get(k) for k in ("points", "mode", "size", "read_s", "convert_s",
                                           "first_frame_ms", "median_frame_ms", "frames",
                                           "peak_rss_mib", "settings", "paraview", "opengl",
                                           "covered_share", "converted", "loadavg_before",
                                           "loadavg_after")}
                   for r in results]
        with open(args.json, "w") as f:
            json.dump({"results": summary, "timing": results[0].get("timing")}, f, indent=2)
            f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
