#!/usr/bin/env python3
"""Wall benchmarks: runs real tessera-server ranks under mpiexec and the
headless tessera-client along a camera path, then reads back the per-frame
statistics and the captured wall images, and compares images with
OpenImageIO (oiiotool --diff, the comparison idiff makes).

Three benchmarks use it (each has a shell wrapper in scripts/):
  ooc      out-of-core default against the in-memory draw-everything path
           (frame times, image accuracy, stall frames with and without
           prefetching): scripts/bench_ooc.sh
  quality  image error against frame time over a sweep of quality settings,
           against a conservative finest-level reference: scripts/bench_quality.sh
  scaling  1 to 8 servers, strong and weak: scripts/bench_scaling.sh

Each draws one scene: the generated plant (the default, with its own camera
paths) or a mesh file (--mesh), built once into a dataset cached by content;
the draw-everything baseline draws the same triangles in memory, and a scene
given without a path plays its generated orbit (one file for every run).

Timing: frames whose camera was marked for capture also write PNGs inside
their frame, so frame-time figures are taken over the other frames only, and
image figures over the captured ones. Frame time of a wall frame is its
slowest tile's (frame_ms in stats.csv: camera to swap, barrier included).
"""

import csv
import hashlib
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
import procs  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# [SECTION] statistics


def median(values):
    values = sorted(values)
    n = len(values)
    if n == 0:
        return float("nan")
    return values[n // 2] if n % 2 else 0.5 * (values[n // 2 - 1] + values[n // 2])


def percentile(values, p):
    """Nearest-rank percentile, as tessera-client's summary computes it."""
    values = sorted(values)
    if not values:
        return float("nan")
    rank = max(1, math.ceil(p / 100.0 * len(values)))
    return values[min(rank, len(values)) - 1]


def mean(values):
    values = list(values)
    return sum(values) / len(values) if values else float("nan")


class BenchError(RuntimeError):
    """A run that did not complete: the message names the command, what went
    wrong and where its logs are."""


# [SECTION] tools and inputs


class Tools:
    """The built programs and the MPI launcher the build found."""

    def __init__(self, build_dir):
        self.build_dir = os.path.abspath(build_dir)
        self.bin = os.path.join(self.build_dir, "bin")
        for name in ("tessera-server", "tessera-client", "tessera-build"):
            if not os.access(os.path.join(self.bin, name), os.X_OK):
                raise BenchError("%s not found in %s: build it first (scripts/build.sh, or "
                                 "cmake --build %s --target %s)" % (name, self.bin, self.build_dir, name))
        self.oiiotool = shutil.which("oiiotool")
        if self.oiiotool is None:
            raise BenchError("oiiotool not found: install openimageio-tools (scripts/setup.sh)")
        self.mpiexec = None
        cache = os.path.join(self.build_dir, "CMakeCache.txt")
        if os.path.exists(cache):
            with open(cache) as f:
                for line in f:
                    if line.startswith("TESSERA_MPIEXEC:INTERNAL="):
                        self.mpiexec = line.split("=", 1)[1].strip() or None
        self.mpiexec = self.mpiexec or shutil.which("mpiexec.mpich") or "mpiexec"

    def path(self, name):
        return os.path.join(self.bin, name)


def wall_tiles(wall_file):
    """(tile count, wall width px, wall height px) of a wall file."""
    with open(wall_file) as f:
        wall = json.load(f)["wall"]
    columns, rows = int(wall["columns"]), int(wall["rows"])
    width, height = (int(v) for v in wall["tile_pixels"])
    return columns * rows, columns * width, rows * height


def path_frame_count(path_file, rate_hz):
    """Frames the client plays of a whole path at rate_hz (floor(duration * rate) + 1)."""
    times = []
    with open(path_file) as f:
        for line in f:
            words = line.split("#", 1)[0].split()
            if words:
                times.append(float(words[0]))
    if len(times) < 2:
        raise BenchError("%s: fewer than two keyframes" % path_file)
    return int(math.floor((times[-1] - times[0]) * rate_hz + 1e-9)) + 1


def ensure_dataset(tools, triangles, seed, cache_dir, log=print):
    """The plant dataset of `triangles` and `seed` under cache_dir, cached
    as ensure_mesh_dataset() caches a mesh's: by the tessera-build binary
    too, so a dataset of an older builder is not taken for today's."""
    return _cached_build(tools, "plant:%d:%d" % (triangles, seed), "plant_%d_%d" % (triangles, seed),
                         {"plant": {"triangles": triangles, "seed": seed}}, {}, [], cache_dir, log)


def _sha256(file_name):
    digest = hashlib.sha256()
    with open(file_name, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def ensure_mesh_dataset(tools, mesh, build_args, cache_dir, log=print):
    """The dataset of the mesh file `mesh` built with the tessera-build
    options `build_args`, under cache_dir, cached by content: a second run
    reuses it, an edited file or other options get a dataset of their own."""
    stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in os.path.splitext(os.path.basename(mesh))[0])
    return _cached_build(tools, os.path.abspath(mesh), stem, {"mesh_sha256": _sha256(mesh)},
                         {"mesh": os.path.abspath(mesh)}, build_args, cache_dir, log)


def _cached_build(tools, source, stem, what, also, build_args, cache_dir, log):
    """The dataset tessera-build makes of `source` with `build_args`, under
    cache_dir. Its name holds a hash of `what` (the input: a file's bytes, a
    generator's parameters), the options and the tessera-build binary (a
    dataset of an older builder is not today's); `also` goes into the record
    only (where a file was). It is built into a scratch
    directory, renamed into place once tessera-build succeeded, and only then
    given its record (NAME.source.json); a directory without its record (a
    build that was cut short) is never used, it is built again."""
    os.makedirs(cache_dir, exist_ok=True)
    builder = tools.path("tessera-build")
    keyed = dict(what, build_args=list(build_args), builder_sha256=_sha256(builder))
    key = hashlib.sha256(json.dumps(keyed, sort_keys=True).encode()).hexdigest()[:16]
    record = dict(also, **keyed)
    out = os.path.join(cache_dir, "%s-%s.tess" % (stem, key))
    record_file = out + ".source.json"
    if os.path.isdir(out) and os.path.exists(record_file):
        log("dataset of %s: %s (built before from the same input, options and builder)" % (stem, out))
        return out
    scratch = "%s.partial-%d" % (out, os.getpid())
    for left in (out, scratch, record_file):  # an unrecorded directory: a build cut short
        if os.path.isdir(left):
            shutil.rmtree(left)
        elif os.path.exists(left):
            os.remove(left)
    cmd = [builder, source, "-o", scratch, *build_args]
    log("building dataset: " + " ".join(cmd))
    t0 = time.monotonic()
    with open(out + ".build.log", "w") as logfile:
        code = subprocess.call(cmd, stdout=logfile, stderr=subprocess.STDOUT)
    if code != 0 or not os.path.isdir(scratch):
        if os.path.isdir(scratch):
            shutil.rmtree(scratch)
        raise BenchError("tessera-build %s failed (status %d), log: %s.build.log:\n%s" %
                         (source, code, out, _tail(out + ".build.log", 8)))
    os.rename(scratch, out)
    with open(record_file + ".tmp", "w") as f:
        json.dump(record, f, indent=2)
        f.write("\n")
    os.rename(record_file + ".tmp", record_file)
    log("  built in %.1f s" % (time.monotonic() - t0))
    return out


def _manifest(dataset):
    manifest = os.path.join(dataset, "dataset.json")
    try:
        with open(manifest) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise BenchError("%s: cannot read it (%s); is %s a dataset made by tessera-build?" % (manifest, e, dataset))


def dataset_triangles(dataset):
    """The finest levels' triangle count of a dataset (its dataset.json),
    or its points for a point dataset."""
    manifest = _manifest(dataset)
    try:
        return int(manifest["points_finest"] if "points_finest" in manifest else manifest["triangles_finest"])
    except (ValueError, KeyError) as e:
        raise BenchError("%s/dataset.json: no triangle or point count (%s)" % (dataset, e))


def is_point_dataset(dataset):
    """Whether tessera-build made `dataset` of a point cloud."""
    return "points_finest" in _manifest(dataset)


def ensure_point_dataset(tools, source, build_args, cache_dir, log=print):
    """The point dataset of `source` (a generator, points:KIND:N[:SEED], or a
    PLY or HDF5 file, cached by its bytes) built with `build_args`, under
    cache_dir."""
    if os.path.isfile(source):
        stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in os.path.splitext(os.path.basename(source))[0])
        return _cached_build(tools, os.path.abspath(source), stem, {"points_sha256": _sha256(source)},
                             {"points": os.path.abspath(source)}, build_args, cache_dir, log)
    if not source.startswith("points:"):
        raise BenchError("--points %s: neither a file nor a generator (points:clustered:N[:SEED], "
                         "points:scanned:N[:SEED])" % source)
    stem = "".join(c if c.isalnum() else "_" for c in source)
    return _cached_build(tools, source, stem, {"points": source}, {}, build_args, cache_dir, log)


# [SECTION] scenes and camera paths

# The scene of the small modes (scripts/bench_*.sh --small), on which their
# floors were measured: --check holds only it to them.
SMALL_SCENE = "plant:300000:1"

# The plant's own camera paths, by name.
PLANT_PATHS = {
    "interior": "config/paths/plant_flythrough.path",
    "exterior": "config/paths/plant_orbit.path",
}


class Scene:
    """What a benchmark draws. `name` labels every row it measured (the mesh
    file's name, or plant:TRIANGLES:SEED); `memory_args` are the
    tessera-server options that draw the same triangles in memory (the
    draw-everything baseline), None when nobody said what the dataset was
    built from; `dataset` is the dataset directory; `triangles` its finest
    levels' count; `plant` whether the plant's own paths apply. A point
    dataset (`points`) has no in-memory path: its draw-everything baseline
    (`memory_args`, with the run's tessera-server options after them) is the
    same dataset with every leaf at its finest level, each frame waiting for
    every level it wants, so the cache and GPU budgets must hold them
    (--server-args "--cache-mb M --gpu-mb M")."""

    def __init__(self, name, memory_args, dataset, triangles, plant, description, points=False):
        self.name = name
        self.memory_args = memory_args
        self.dataset = dataset
        self.triangles = triangles
        self.plant = plant
        self.description = description
        self.points = points

    def everything_label(self):
        return "draw every point (finest level)" if self.points else "draw everything (in memory)"


# The baseline of a point dataset: every leaf's finest level, waited for.
POINTS_EVERYTHING = ["--lod", "off", "--fetch-wait-ms", "600000"]


def point_scene(name, dataset, what):
    points = dataset_triangles(dataset)
    return Scene(name, ["--dataset", dataset] + POINTS_EVERYTHING, dataset, points, False,
                 "%s (%d points)" % (what, points), points=True)


def add_scene_options(ap, triangles_default):
    """The options that choose the scene, the same in every wall benchmark."""
    group = ap.add_argument_group("scene (default: the generated plant)")
    group.add_argument("--mesh", help="a mesh file (.obj, .ply, .stl): built once into a dataset under --datasets "
                                      "(cached by its bytes and the build options); the draw-everything baseline "
                                      "draws the same file in memory (tessera-server --mesh)")
    group.add_argument("--dataset", help="a dataset already built by tessera-build: of --mesh FILE when given, or "
                                         "of the plant when --plant says so (the baseline draws what it came from)")
    group.add_argument("--plant", action="store_true",
                       help="with --dataset: it was built from plant:TRIANGLES:SEED (the baseline draws that plant)")
    group.add_argument("--triangles", type=int, default=triangles_default, help="the generated plant's triangles")
    group.add_argument("--seed", type=int, default=1, help="the generated plant's seed")
    group.add_argument("--datasets", default=os.path.join(ROOT, "out", "datasets"),
                       help="where built datasets are kept and reused")
    group.add_argument("--points",
                       help="a point cloud: a generator (points:clustered:N[:SEED], points:scanned:N[:SEED]) or a "
                            "PLY or HDF5 file, built once into a point dataset under --datasets; the baseline draws "
                            "every point of it at the finest level (give --server-args \"--cache-mb M --gpu-mb M\" "
                            "that hold them)")
    group.add_argument("--build-args", default="",
                       help="more tessera-build options for the dataset of --mesh or --points (part of its cache "
                            "key)")


def resolve_scene(tools, args, baseline=True, log=print):
    """The Scene the options name, its dataset built when needed. With
    `baseline` (the benchmark draws everything in memory as well), a
    --dataset must come with what it was built from (--mesh or --plant):
    a dataset does not record it, and a baseline of other triangles would
    make the speed-up and the image figures meaningless."""
    if getattr(args, "points", None):
        if args.mesh or args.plant:
            raise BenchError("--points names a scene of its own; leave out --mesh and --plant")
        dataset = args.dataset or ensure_point_dataset(tools, args.points, args.build_args.split(), args.datasets, log)
        if not is_point_dataset(dataset):
            raise BenchError("--dataset %s holds triangles, not the points of --points %s" % (dataset, args.points))
        name = os.path.basename(args.points) if os.path.isfile(args.points) else args.points
        scene = point_scene(name, dataset, "point cloud " + name)
        how = "every point at the finest level, tessera-server %s" % " ".join(POINTS_EVERYTHING)
    elif args.dataset and not args.mesh and not args.plant and is_point_dataset(args.dataset):
        name = os.path.basename(os.path.normpath(args.dataset))
        scene = point_scene(name, args.dataset, "point dataset " + name)
        how = "every point at the finest level, tessera-server %s" % " ".join(POINTS_EVERYTHING)
    elif args.mesh:
        if args.plant:
            raise BenchError("--mesh and --plant name two scenes; give one")
        if not os.path.isfile(args.mesh):
            raise BenchError("--mesh %s: no such file" % args.mesh)
        mesh = os.path.abspath(args.mesh)
        dataset = args.dataset or ensure_mesh_dataset(tools, mesh, args.build_args.split(), args.datasets, log)
        name = os.path.basename(mesh)
        triangles = dataset_triangles(dataset)
        scene = Scene(name, ["--mesh", mesh], dataset, triangles, False,
                      "%s (%d triangles)" % (name, triangles))
        how = "tessera-server --mesh %s" % mesh
    elif args.dataset and not args.plant:
        if baseline:
            raise BenchError("--dataset %s: say what it was built from, for the draw-everything baseline to draw "
                             "the same triangles in memory: --mesh FILE (the mesh it was built from) or --plant "
                             "(it is plant:%d:%d, as --triangles and --seed say)%s" %
                             (args.dataset, args.triangles, args.seed,
                              "; or leave the baseline out with --no-baseline" if hasattr(args, "no_baseline") else ""))
        name = os.path.basename(os.path.normpath(args.dataset))
        triangles = dataset_triangles(args.dataset)
        scene = Scene(name, None, args.dataset, triangles, False, "dataset %s (%d triangles)" % (name, triangles))
        how = "none"
    else:
        dataset = args.dataset or ensure_dataset(tools, args.triangles, args.seed, args.datasets, log)
        name = "plant:%d:%d" % (args.triangles, args.seed)
        scene = Scene(name, ["--triangles", args.triangles, "--seed", args.seed], dataset, args.triangles, True,
                      "plant of %d triangles (seed %d)" % (args.triangles, args.seed))
        how = "the generated plant, tessera-server --triangles %d --seed %d" % (args.triangles, args.seed)
    log("scene %s: dataset %s; draw-everything baseline: %s" % (scene.name, scene.dataset,
                                                                how if baseline else "left out"))
    return scene


def scene_orbit(tools, scene, wall, out_dir, log=print):
    """The scene's generated orbit for `wall` (the camera that fits the whole
    model in view and circles it), written once into out_dir by
    tessera-render --write-path, so that every run of a benchmark, the
    baseline included, replays the same file. Returns its path."""
    render = tools.path("tessera-render")
    try:
        helptext = subprocess.run([render, "--help"], capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.TimeoutExpired) as e:
        raise BenchError("%s --help: %s" % (render, e))
    if "--write-path" not in helptext:
        raise BenchError("no --path given, and %s cannot write a scene's orbit (it has no --write-path): give "
                         "--path FILE" % render)
    os.makedirs(out_dir, exist_ok=True)
    stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in scene.name)
    path = os.path.join(out_dir, "%s_orbit.path" % stem)
    cmd = [render, "--wall", wall, "--dataset", scene.dataset, "--write-path", path]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or not os.path.exists(path):
        raise BenchError("%s exited %d without writing the orbit:\n%s%s" %
                         (" ".join(cmd), proc.returncode, proc.stdout[-1500:], proc.stderr[-1500:]))
    log("path: the generated orbit of %s, written by: %s" % (scene.name, " ".join(cmd)))
    return path


def shown(file_name):
    """A file's name as the benchmarks print it: relative to the checkout
    when inside it, else absolute."""
    relative = os.path.relpath(file_name, ROOT)
    return os.path.abspath(file_name) if relative.startswith("..") else relative


def resolve_path(tools, scene, given, wall, out_dir, log=print):
    """(label, file) of the camera path `given`: a plant path's name, a
    path file, or None for the scene's default (the plant's interior walk,
    another scene's generated orbit)."""
    if not given:
        if scene.plant:
            given = "interior"
        else:
            path = scene_orbit(tools, scene, wall, out_dir, log)
            return "orbit", path
    if given in PLANT_PATHS:
        if scene.memory_args is not None and not scene.plant:
            raise BenchError("--path %s is the plant's; %s needs --path FILE, or no --path for its generated "
                             "orbit" % (given, scene.name))
        return given, os.path.join(ROOT, PLANT_PATHS[given])
    if not os.path.isfile(given):
        raise BenchError("--path %s: no such file; valid: %s or a .path file" % (given, ", ".join(PLANT_PATHS)))
    return os.path.splitext(os.path.basename(given))[0], os.path.abspath(given)


# [SECTION] one wall run


class RunSpec:
    """One wall configuration: what the servers draw and how the client plays
    the path. `scene` is ["--dataset", DIR] or ["--triangles", N, "--seed", S];
    `server_args` are further tessera-server options, `client_args` further
    tessera-client options."""

    def __init__(self, name, wall, path, rate_hz, frames, scene, server_args=(), capture_frames=(),
                 max_fps=0.0, pace="lockstep", timeout_s=None, client_args=()):
        self.name = name
        self.wall = wall
        self.path = path
        self.rate_hz = rate_hz
        self.frames = frames
        self.scene = [str(v) for v in scene]
        self.server_args = [str(v) for v in server_args]
        self.capture_frames = sorted(set(int(k) for k in capture_frames))
        self.max_fps = max_fps
        self.pace = pace
        self.timeout_s = timeout_s
        self.client_args = [str(v) for v in client_args]

    def describe(self):
        return " ".join(self.scene + self.server_args + (["--max-fps", "%g" % self.max_fps] if self.max_fps else []))


class RunResult:
    """What one run left: per path frame (k, 0-based) the wall figures, the
    captured wall images by k, the servers' peak memory and their choices."""

    def __init__(self, spec, out_dir, frames, images, peak_rss_mib, choices, elapsed_s):
        self.spec = spec
        self.out_dir = out_dir
        self.frames = frames            # {k: dict(frame_ms, stalled, triangles, ...)}
        self.images = images            # {k: path of the wall PNG}
        self.peak_rss_mib = peak_rss_mib  # [per tile]
        self.choices = choices          # server lines saying what the tiles chose
        self.elapsed_s = elapsed_s

    def timed(self):
        """Frame times (ms) of the frames that wrote no capture."""
        return [f["frame_ms"] for k, f in sorted(self.frames.items()) if k not in self.images]

    def stall_share(self):
        frames = list(self.frames.values())
        return sum(1 for f in frames if f["stalled"]) / len(frames) if frames else float("nan")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_listening(client, client_log, timeout_s=30):
    """True once `client` says it listens (its log), False when it exits first
    or stays silent for `timeout_s`."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with open(client_log) as f:
            if "listening on" in f.read():
                return True
        if client.poll() is not None:
            return False
        time.sleep(0.05)
    return False


def _tail(file_name, lines=25):
    try:
        with open(file_name, errors="replace") as f:
            return "".join(f.readlines()[-lines:])
    except OSError:
        return "(no log)"


def drawn_at_rest(row):
    """Whether a stats.csv row is of a frame the tiles drew again, finer,
    while the camera rested (tessera-server --refine-at-rest)."""
    return row.get("refine") in ("refining", "rest-exact")


def _read_frames(stats_csv, tiles):
    """Per path frame k (seq - 1): the slowest tile's frame time and the wall's
    sums, over the frame drawn when camera k arrived (frames drawn again at
    rest are left out). Raises when a frame misses a tile or tiles drew
    different cameras."""
    by_frame = {}
    with open(stats_csv, newline="") as f:
        for row in csv.DictReader(f):
            if not drawn_at_rest(row):
                by_frame.setdefault(int(row["frame"]), []).append(row)
    frames = {}
    for number, rows in sorted(by_frame.items()):
        seqs = {int(r["seq"]) for r in rows}
        if len(rows) != tiles or len({int(r["tile"]) for r in rows}) != tiles or len(seqs) != 1:
            raise BenchError("%s: server frame %d has %d rows of %d tiles, cameras %s" %
                             (stats_csv, number, len(rows), tiles, sorted(seqs)))
        k = seqs.pop() - 1
        frames[k] = {
            "frame_ms": max(float(r["frame_ms"]) for r in rows),
            "cpu_ms_max": max(float(r["cpu_ms"]) for r in rows),
            "cpu_ms_mean": mean(float(r["cpu_ms"]) for r in rows),
            "stalled": any(int(r["stalls"]) > 0 for r in rows),
            "stalls": sum(int(r["stalls"]) for r in rows),
            "triangles": sum(int(r["triangles"]) for r in rows),
            "nodes_drawn": sum(int(r["nodes_drawn"]) for r in rows),
            "bytes_demand": sum(int(r["bytes_demand"]) for r in rows),
            "bytes_prefetch": sum(int(r["bytes_prefetch"]) for r in rows),
            "resident_bytes": max(int(r["resident_bytes"]) for r in rows),
            "visibility_ms": max(float(r["visibility_ms"]) for r in rows),
            "fetch_wait_ms": max(float(r["fetch_wait_ms"]) for r in rows),
            "tiles": len(rows),
            "back_drawn": sum(1 for r in rows if int(r["back_pass"]) == 3),  # protocol.h kBackPassDrawn
        }
    return frames


def run_wall(tools, spec, out_dir, log=print):
    """Runs one wall configuration to the end of its frames and returns its
    RunResult. Writes into out_dir (emptied first): stats.csv, summary.json,
    client.log, servers.log and capture/ (tile and wall PNGs). Raises
    BenchError when a process fails, hangs past the time limit, or leaves
    frames or images missing."""
    if os.path.isdir(out_dir):
        shutil.rmtree(out_dir)
    capture_dir = os.path.join(out_dir, "capture")
    os.makedirs(capture_dir)
    tiles, _, _ = wall_tiles(spec.wall)
    frames = spec.frames or path_frame_count(spec.path, spec.rate_hz)

    def client_cmd_for(port):
        cmd = [tools.path("tessera-client"), "--wall", spec.wall, "--port", str(port), "--out", out_dir,
               "--path", spec.path, "--rate", "%g" % spec.rate_hz, "--frames", str(frames),
               "--pace", spec.pace, "--mosaic-every", "0", "--connect-timeout", "120",
               "--summary-json", os.path.join(out_dir, "summary.json")]
        if spec.capture_frames:
            cmd += ["--capture-frames", ",".join(str(k) for k in spec.capture_frames)]
        return cmd + spec.client_args

    port = _free_port()
    client_cmd = client_cmd_for(port)
    server_cmd = [tools.mpiexec, "-n", str(tiles), tools.path("tessera-server"), "--wall", spec.wall,
                  "--client", "127.0.0.1:%d" % port, "--display", "headless", "--capture-dir", capture_dir,
                  *spec.scene, *spec.server_args]
    if spec.max_fps:
        server_cmd += ["--max-fps", "%g" % spec.max_fps]
    log("  %s: %s" % (spec.name, spec.describe()))
    # llvmpipe threads per rank: the machine's cores shared among the ranks (as scripts/run_wall.sh).
    env = dict(os.environ, LP_NUM_THREADS=str(max(1, (os.cpu_count() or 1) // tiles)))
    client_log = os.path.join(out_dir, "client.log")
    server_log = os.path.join(out_dir, "servers.log")
    timeout_s = spec.timeout_s or 120 + 30.0 * frames
    t0 = time.monotonic()
    with open(client_log, "w") as clog, open(server_log, "w") as slog:
        # The client listens before mpiexec starts: MPICH's processes open
        # connections of their own, and one may take the port picked above
        # while it is free. A port taken anyway is picked again.
        for attempt in range(5):
            client = subprocess.Popen(client_cmd, stdout=clog, stderr=subprocess.STDOUT, start_new_session=True)
            listening = _wait_listening(client, client_log)
            if listening or "Address already in use" not in _tail(client_log, 5) or attempt == 4:
                break
            port = _free_port()
            client_cmd = client_cmd_for(port)
            server_cmd[server_cmd.index("--client") + 1] = "127.0.0.1:%d" % port
        with open(os.path.join(out_dir, "command.txt"), "w") as f:
            f.write(" ".join(client_cmd) + " &\n" + " ".join(server_cmd) + "\n")
        servers = subprocess.Popen(server_cmd, env=env, stdout=slog, stderr=subprocess.STDOUT,
                                   start_new_session=True)
        try:
            while client.poll() is None:
                if servers.poll() is not None:
                    # Servers gone first: give the client a moment to say what it saw.
                    try:
                        client.wait(timeout=5)
                    except subprocess.TimeoutExpired:
                        pass
                    break
                if time.monotonic() - t0 > timeout_s:
                    raise BenchError("%s: no end after %.0f s (%d frames): the wall hangs.\n"
                                     "commands: %s\nclient log tail:\n%s\nserver log tail:\n%s" %
                                     (spec.name, timeout_s, frames, os.path.join(out_dir, "command.txt"),
                                      _tail(client_log), _tail(server_log)))
                time.sleep(0.1)
            try:
                servers.wait(timeout=30)
            except subprocess.TimeoutExpired:
                raise BenchError("%s: the servers did not exit 30 s after the client finished.\nserver log tail:\n%s"
                                 % (spec.name, _tail(server_log)))
        finally:
            procs.stop_group(client)
            procs.stop_group(servers)
    elapsed_s = time.monotonic() - t0
    if client.returncode != 0 or servers.returncode != 0:
        raise BenchError("%s: tessera-client exited %s, servers (mpiexec) exited %s.\ncommands: %s\n"
                         "client log tail:\n%s\nserver log tail:\n%s" %
                         (spec.name, client.returncode, servers.returncode, os.path.join(out_dir, "command.txt"),
                          _tail(client_log), _tail(server_log)))
    per_frame = _read_frames(os.path.join(out_dir, "stats.csv"), tiles)
    missing = [k for k in range(frames) if k not in per_frame]
    if missing:
        raise BenchError("%s: stats.csv lacks path frames %s" % (spec.name, missing[:10]))
    images = {}
    for k in spec.capture_frames:
        image = os.path.join(capture_dir, "wall_seq%06d.png" % (k + 1))
        if not os.path.exists(image):
            raise BenchError("%s: frame %d was marked for capture but %s was not written" % (spec.name, k, image))
        images[k] = image
    peak, choices = [], []
    with open(server_log, errors="replace") as f:
        for line in f:
            if "peak resident memory" in line:
                try:
                    peak.append(float(line.rsplit("peak resident memory", 1)[1].split()[0]))
                except (IndexError, ValueError):
                    pass
            elif not line.startswith("[tile"):
                choices.append(line.rstrip())
    return RunResult(spec, out_dir, per_frame, images, peak, choices, elapsed_s)


# [SECTION] image comparison


def compare_images(tools, pairs, threshold):
    """Compares each (image, reference) pair with OpenImageIO (oiiotool --diff,
    the comparison idiff makes, all pairs in one process). Returns one dict
    per pair: correct_pct (share of pixels whose every channel is within
    `threshold` of the reference, 0..1 scale), psnr_db (inf when equal),
    mean_error, rms_error and max_error (0..1)."""
    if not pairs:
        return []
    # A warning threshold under one 8-bit step makes oiiotool print the
    # figures of every pair that differs at all; equal pairs print PASS only.
    cmd = [tools.oiiotool, "--warn", "1e-6", "--fail", "%g" % threshold, "--failpercent", "0"]
    for n, (image, reference) in enumerate(pairs):
        cmd += ([] if n == 0 else ["--pop", "--pop"]) + [image, reference, "--diff"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    blocks = []
    for line in proc.stdout.splitlines():
        words = line.replace("=", " = ").split()
        if line.startswith("Computing diff of"):
            blocks.append({"mean_error": 0.0, "rms_error": 0.0, "psnr_db": float("inf"), "max_error": 0.0,
                           "over": 0})
        elif not blocks:
            continue
        elif words[:2] == ["Mean", "error"]:
            blocks[-1]["mean_error"] = float(words[-1])
        elif words[:2] == ["RMS", "error"]:
            blocks[-1]["rms_error"] = float(words[-1])
        elif words[:2] == ["Peak", "SNR"]:
            blocks[-1]["psnr_db"] = float(words[-1])
        elif words[:2] == ["Max", "error"]:
            blocks[-1]["max_error"] = float(words[3])
        elif len(words) >= 5 and words[1] == "pixels" and words[3] == "over":
            if abs(float(words[4]) - threshold) <= 1e-9 + 1e-6 * threshold:
                blocks[-1]["over"] = int(words[0])
    if len(blocks) != len(pairs):
        raise BenchError("oiiotool compared %d of %d image pairs (status %d):\n%s%s" %
                         (len(blocks), len(pairs), proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:]))
    for (_, reference), figures in zip(pairs, blocks):
        width, height = _png_size(reference)
        figures["correct_pct"] = 100.0 * (1.0 - figures["over"] / float(width * height))
        if figures["rms_error"] == 0.0:
            figures["psnr_db"] = float("inf")
    return blocks


def _png_size(file_name):
    with open(file_name, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n":
        raise BenchError("%s: not a PNG" % file_name)
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


# The renderer's clear colour (render/gl_common.h kBackground).
BACKGROUND = (0.10, 0.12, 0.15)


def coverage(tools, images, threshold, scratch_dir):
    """Per image (in order), the share of its pixels (%) that the scene
    covers: those with a channel more than `threshold` from the background
    colour. Measured with compare_images against a blank image of the
    background written into scratch_dir, so a comparison that called every
    pair equal would say 0% here."""
    images = list(images)
    os.makedirs(scratch_dir, exist_ok=True)
    blanks = {}
    for image in images:
        size = _png_size(image)
        if size not in blanks:
            blank = os.path.join(scratch_dir, "background_%dx%d.png" % size)
            cmd = [tools.oiiotool, "--pattern", "constant:color=%g,%g,%g" % BACKGROUND, "%dx%d" % size, "3",
                   "-d", "uint8", "-o", blank]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise BenchError("%s: %s" % (" ".join(cmd), proc.stderr.strip()))
            blanks[size] = blank
    figures = compare_images(tools, [(image, blanks[_png_size(image)]) for image in images], threshold)
    return [100.0 - f["correct_pct"] for f in figures]


def compare_runs(tools, run, reference, threshold):
    """Per frame k captured by both runs: compare_images(run's, reference's)."""
    frames = [k for k in sorted(run.images) if k in reference.images]
    figures = compare_images(tools, [(run.images[k], reference.images[k]) for k in frames], threshold)
    return dict(zip(frames, figures))


def accuracy_figures(comparisons):
    correct = [c["correct_pct"] for c in comparisons.values()]
    psnr = [c["psnr_db"] for c in comparisons.values()]
    return {
        "compared_frames": len(correct),
        "correct_pct_median": median(correct),
        "correct_pct_mean": mean(correct),
        "correct_pct_min": min(correct) if correct else float("nan"),
        "psnr_db_median": median(psnr),
        "mean_error_mean": mean(c["mean_error"] for c in comparisons.values()),
    }


def time_figures(run):
    timed = run.timed()
    frames = list(run.frames.values())
    return {
        "frames": len(frames),
        "timed_frames": len(timed),
        "frame_ms_median": median(timed),
        "frame_ms_p95": percentile(timed, 95),
        "stall_frames_pct": 100.0 * run.stall_share(),
        "triangles_median": median(f["triangles"] for f in frames),
        "bytes_demand_mib": sum(f["bytes_demand"] for f in frames) / 2.0 ** 20,
        "bytes_prefetch_mib": sum(f["bytes_prefetch"] for f in frames) / 2.0 ** 20,
        "resident_max_mib": max(f["resident_bytes"] for f in frames) / 2.0 ** 20 if frames else 0.0,
        "peak_rss_mib_max": max(run.peak_rss_mib) if run.peak_rss_mib else float("nan"),
        # tile frames whose back pass drew the back faces (--back-faces auto found them)
        "back_drawn_pct": 100.0 * sum(f["back_drawn"] for f in frames) / max(1, sum(f["tiles"] for f in frames)),
    }


# [SECTION] output


def fmt(value, digits=1):
    if value is None or value == "":
        return "-"
    if isinstance(value, float):
        if math.isnan(value):
            return "-"
        if math.isinf(value):
            return "inf"
        return "%.*f" % (digits, value)
    return str(value)


def print_table(columns, rows, out=sys.stdout):
    """columns: [(key, title, digits)]; rows: dicts."""
    cells = [[title for _, title, _ in columns]]
    for row in rows:
        cells.append([fmt(row.get(key), digits) for key, _, digits in columns])
    widths = [max(len(r[i]) for r in cells) for i in range(len(columns))]
    for n, r in enumerate(cells):
        out.write("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))) + "\n")
        if n == 0:
            out.write("  ".join("-" * w for w in widths) + "\n")


class NotPlotted:
    """A false value standing for a plot that was not drawn; .reason says why."""

    def __init__(self, reason):
        self.reason = reason

    def __bool__(self):
        return False


def write_table(file_name, title, columns, rows):
    """Prints the title and table to the terminal and writes both to file_name."""
    print()
    print(title)
    with open(file_name, "w") as table:
        table.write(title + "\n")
        for out in (sys.stdout, table):
            print_table(columns, rows, out)


def write_csv(file_name, columns, rows):
    with open(file_name, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_csv_value(row.get(c)) for c in columns])


def _csv_value(value):
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        if math.isinf(value):
            return "inf"
        return "%.6g" % value
    return "" if value is None else value


def write_frames_csv(file_name, entries):
    """entries: [(labels dict (scene, path, setting), RunResult, comparisons
    dict)]: one row per path frame."""
    columns = ["scene", "path", "setting", "frame", "captured", "frame_ms", "cpu_ms_max", "stalled", "triangles",
               "bytes_demand", "bytes_prefetch", "correct_pct", "psnr_db", "mean_error"]
    rows = []
    for labels, run, comparisons in entries:
        for k, f in sorted(run.frames.items()):
            c = comparisons.get(k, {})
            rows.append(dict(labels, frame=k, captured=int(k in run.images), frame_ms=f["frame_ms"],
                             cpu_ms_max=f["cpu_ms_max"], stalled=int(f["stalled"]), triangles=f["triangles"],
                             bytes_demand=f["bytes_demand"], bytes_prefetch=f["bytes_prefetch"],
                             correct_pct=c.get("correct_pct"), psnr_db=c.get("psnr_db"),
                             mean_error=c.get("mean_error")))
    write_csv(file_name, columns, rows)


class Floors:
    """The floors of a benchmark's small mode under --check: each bound is
    printed with its figure, and every miss is counted. A floor is a bound
    that a correct run clears with a margin and a broken one misses; the
    benchmark states next to each the figure measured and why the bound."""

    def __init__(self):
        self.missed = []

    def _say(self, ok, what, value, relation, bound):
        def number(v):
            v = float(v)
            return ("%.3f" % v).rstrip("0").rstrip(".") if v == v and abs(v) < 1e15 else fmt(v, 3)
        line = "%s %s %s %s" % (what, number(value), relation, number(bound))
        print("check: %s %s" % ("floor held:" if ok else "FLOOR MISSED:", line))
        if not ok:
            self.missed.append(line)

    def at_least(self, what, value, bound):
        self._say(value == value and value >= bound, what, value, ">=", bound)

    def at_most(self, what, value, bound):
        self._say(value == value and value <= bound, what, value, "<=", bound)


def figure(row, key):
    """A CSV field as a number: NaN when empty or not a number."""
    try:
        return float(row.get(key, ""))
    except ValueError:
        return float("nan")


def evenly_spaced(frames, count, skip=0):
    """`count` path frames spread over [skip, frames), the last frame included."""
    count = max(1, min(count, frames - skip))
    if count == 1:
        return [frames - 1]
    step = (frames - 1 - skip) / float(count - 1)
    return sorted({skip + int(round(i * step)) for i in range(count)})
