"""The benchmarks on a scene of the user's: scripts/bench_quality.sh --small
--mesh ../shared/data/models/spot.obj (4 headless tile servers) builds the
mesh into a dataset, plays the scene's generated orbit and draws the same
mesh in memory as its draw-everything baseline.

Checked:
- the benchmark completes and its own --check passes (every row names the
  scene; the reference's frames show the model);
- the draw-everything row of quality.csv names spot.obj as its scene and
  drew it with tessera-server --mesh (the benchmark used to draw the
  generated plant there whatever the dataset: putting that back fails here);
- given no --path, every run (the baseline's too) played the one orbit file
  tessera-render --write-path wrote for the scene;
- the dataset cache: a second request reuses the dataset without building;
  a directory without its record (a build cut short) is built again; a file
  with other bytes gets a dataset of its own.
Skipped (77) when ../shared/data/models is absent."""

import csv
import os
import shutil
import subprocess
from harness import *

models = os.environ.get("TESSERA_MODELS_DIR") or os.path.join(SOURCE, "..", "shared", "data", "models")
spot = os.path.join(models, "spot.obj")
if not os.path.isfile(spot):
    print("SKIP: %s is absent (the models live in ../shared/data/models beside the checkout)" % spot)
    sys.exit(77)

sys.path.insert(0, os.path.join(SOURCE, "bench"))
import wall_bench as wb  # noqa: E402

out = tmpdir("bench_mesh")
datasets = os.path.join(out, "datasets")
cmd = [os.path.join(SOURCE, "scripts", "bench_quality.sh"), "--small", "--check", "--no-build", "--mesh", spot,
       "--out", os.path.join(out, "quality"), "--datasets", datasets]
print("running: " + " ".join(cmd), flush=True)
proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
print(proc.stdout[-6000:], flush=True)
if proc.returncode != 0:
    fail("bench_quality.sh --small --mesh spot.obj exited %d" % proc.returncode)

with open(os.path.join(out, "quality", "quality.csv"), newline="") as f:
    rows = list(csv.DictReader(f))
baseline = [r for r in rows if r["setting"] == "draw everything (in memory)"]
if len(baseline) != 1:
    fail("quality.csv has %d draw-everything rows, expected 1" % len(baseline))
row = baseline[0]
print("baseline row: scene %s, options %s, correct %% min %s" % (row["scene"], row["server_options"],
                                                                 row["correct_pct_min"]))
if row["scene"] != "spot.obj":
    fail("the baseline row names scene %r, not spot.obj" % row["scene"])
if row["server_options"].split() != ["--mesh", os.path.abspath(spot)]:
    fail("the baseline drew %r, not --mesh %s" % (row["server_options"], os.path.abspath(spot)))
if any(r["scene"] != "spot.obj" for r in rows):
    fail("rows of other scenes in quality.csv: %s" % sorted({r["scene"] for r in rows}))
# No --path: every run, the baseline included, replayed the one orbit file
# that tessera-render --write-path wrote for the scene.
if {(r["path"], r["path_file"]) for r in rows} != {("orbit", row["path_file"])} or \
        not os.path.isfile(row["path_file"]):
    fail("the runs did not all play the scene's generated orbit: %s" %
         sorted({(r["path"], r["path_file"]) for r in rows}))
commands = set()
for run in os.listdir(os.path.join(out, "quality", "runs")):
    with open(os.path.join(out, "quality", "runs", run, "command.txt")) as f:
        client = f.read().split(" &\n")[0].split()
    commands.add(client[client.index("--path") + 1])
if commands != {row["path_file"]}:
    fail("the clients played %s, not only %s" % (sorted(commands), row["path_file"]))
print("every run played %s" % row["path_file"])

# The cache, through the function the benchmarks call.
tools = wb.Tools(BUILD)
said = []
first = wb.ensure_mesh_dataset(tools, spot, [], datasets, said.append)
if not any("built before" in line for line in said):
    fail("a second request for spot.obj's dataset built it again: %s" % said)
record = first + ".source.json"
os.remove(record)  # as if the build had been cut short after the rename
said = []
again = wb.ensure_mesh_dataset(tools, spot, [], datasets, said.append)
if again != first or not os.path.exists(record) or not any(line.startswith("building") for line in said):
    fail("a dataset without its record was used as it was: %s" % said)
edited = os.path.join(out, "spot.obj")
shutil.copyfile(spot, edited)
with open(edited, "a") as f:
    f.write("# one more line\n")
other = wb.ensure_mesh_dataset(tools, edited, [], datasets, lambda line: None)
if other == first:
    fail("a file with other bytes reused %s" % first)
options = wb.ensure_mesh_dataset(tools, spot, ["--lod", "cluster"], datasets, lambda line: None)
if options == first:
    fail("other build options reused %s" % first)
print("PASS: the baseline drew spot.obj in memory and its row names it; the dataset cache reuses, rebuilds a "
      "partial dataset, and keys by bytes and options")
