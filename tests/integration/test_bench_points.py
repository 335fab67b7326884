"""The benchmarks on a point cloud: scripts/bench_quality.sh --small
--points points:clustered:300000:1 (4 headless tile servers) builds the
generated set into a point dataset, plays its generated orbit, and sweeps
error thresholds and a point budget against every point drawn.

Checked:
- the benchmark completes and its own --check passes (every row names the
  scene; the reference's frames show the points);
- the baseline row is "draw every point (finest level)": the same dataset
  with --lod off and a wait for every level, with the runs' cache options
  (a point dataset has no in-memory path); its images equal the
  reference's (both draw every point);
- the point budget row drew at most the budget on every tile (triangles
  is the points summed over the 4 tiles), fewer than the finest level, and
  its images are not all the reference's (a budget that changed nothing
  fails here);
- the dataset cache: a second request reuses the dataset."""

import csv
import os
import subprocess
from harness import *

sys.path.insert(0, os.path.join(SOURCE, "bench"))
import wall_bench as wb  # noqa: E402

out = tmpdir("bench_points")
datasets = os.path.join(out, "datasets")
spec = "points:clustered:300000:1"
cmd = [os.path.join(SOURCE, "scripts", "bench_quality.sh"), "--small", "--check", "--no-build", "--points", spec,
       "--frames", "6", "--compare-every", "2", "--rest-stops", "0", "--out", os.path.join(out, "quality"),
       "--datasets", datasets]
print("running: " + " ".join(cmd), flush=True)
proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
print(proc.stdout[-6000:], flush=True)
check(proc.returncode == 0, "bench_quality.sh --small --points %s completed and its check passed" % spec)

with open(os.path.join(out, "quality", "quality.csv"), newline="") as f:
    rows = {r["setting"]: r for r in csv.DictReader(f)}
check(all(r["scene"] == spec for r in rows.values()), "every row names %s" % spec)
baseline = rows.get("draw every point (finest level)")
check(baseline is not None, "quality.csv has the draw-every-point row (settings: %s)" % sorted(rows))
options = baseline["server_options"].split()
print("baseline options: " + " ".join(options))
check(options[0] == "--dataset" and "--lod" in options and options[options.index("--lod") + 1] == "off" and
      "--cache-mb" in options, "the baseline draws the dataset with --lod off and the runs' cache options")
check(float(baseline["correct_pct_min"]) == 100.0, "the baseline's images are the reference's")
budgeted = [r for name, r in rows.items() if "point budget" in name]
check(len(budgeted) == 1, "one point-budget setting")
row = budgeted[0]
budget = int(row["server_options"].split("--point-budget")[1].split()[0])
print("budget %d a tile: %s points a frame (median, 4 tiles), reference %s, correct %% min %s" %
      (budget, row["triangles_median"], rows["reference (conservative; finest level)"]["triangles_median"],
       row["correct_pct_min"]))
check(float(row["triangles_median"]) <= 4 * budget, "the budgeted frames drew at most the budget a tile")
check(float(row["triangles_median"]) < float(rows["reference (conservative; finest level)"]["triangles_median"]),
      "the budget drew fewer points than the finest level")
check(float(row["correct_pct_min"]) < 100.0, "the budget changed the image")

said = []
wb.ensure_point_dataset(wb.Tools(BUILD), spec, [], datasets, said.append)
check(any("built before" in line for line in said), "a second request reuses the point dataset: %s" % said)
print("ok: test_bench_points")
