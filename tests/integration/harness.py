"""Helpers for the integration tests: start the real tessera-client and real
tessera-server ranks under mpiexec on loopback, wait for them, read what they
wrote. Each test script is a CTest test; it exits non-zero on failure."""

import atexit
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time

BUILD = os.environ["TESSERA_BUILD_DIR"]
SOURCE = os.environ["TESSERA_SOURCE_DIR"]
MPIEXEC = os.environ.get("TESSERA_MPIEXEC") or "mpiexec.mpich"
BIN = os.path.join(BUILD, "bin")

sys.path.insert(0, os.path.join(SOURCE, "scripts"))
from procs import stop_group, tagged_servers  # noqa: E402,F401  (tagged_servers: for the tests)

# Every process group a test starts. They run in sessions of their own, so
# nothing stops them when the test script ends: a failed check (sys.exit) or
# CTest's timeout (SIGTERM) would leave servers drawing for nobody and slow
# down every test after. At exit, those still running are stopped.
_started = []


def started(proc):
    """Registers `proc` (a process group leader) to be stopped when the test
    ends, if it still runs then; returns it."""
    _started.append(proc)
    return proc


def _stop_leftovers():
    for proc in _started:
        stop_group(proc)


atexit.register(_stop_leftovers)
signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))


def config(name):
    return os.path.join(SOURCE, "config", name)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fail(message):
    print("FAIL: " + message, flush=True)
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)
    print("ok: " + message, flush=True)


def start_client(port, wall, out, *args, log=None):
    cmd = [os.path.join(BIN, "tessera-client"), "--wall", wall, "--port", str(port), "--out", out,
           "--summary-json", os.path.join(out, "summary.json"), *args]
    print("+ " + " ".join(cmd), flush=True)
    return started(subprocess.Popen(cmd, stdout=log or None, stderr=subprocess.STDOUT if log else None))


def start_servers(port, wall, ranks, *args, log=None):
    cmd = [MPIEXEC, "-n", str(ranks), os.path.join(BIN, "tessera-server"), "--wall", wall,
           "--client", "127.0.0.1:%d" % port, *args]
    print("+ " + " ".join(cmd), flush=True)
    env = dict(os.environ, LP_NUM_THREADS="1")
    return started(subprocess.Popen(cmd, env=env, stdout=log or None, stderr=subprocess.STDOUT if log else None,
                                    start_new_session=True))


def wait(proc, timeout, what):
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_group(proc)
        fail("%s did not finish within %d s" % (what, timeout))


def read_stats(out, rest=False):
    """The rows of `out`/stats.csv. The client may be writing it: only whole
    lines count (a file without its whole header line has no rows). Rows of
    frames the tiles drew again while the camera rested (refine "refining" or
    "rest-exact": tessera-server --refine-at-rest) are left out unless
    `rest`."""
    with open(os.path.join(out, "stats.csv"), newline="") as f:
        text = f.read()
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()
    return [r for r in csv.DictReader(lines) if rest or r.get("refine") not in ("refining", "rest-exact")]


def read_summary(out):
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def seqs_by_frame(rows):
    """frame -> {tile: seq}"""
    frames = {}
    for r in rows:
        frames.setdefault(int(r["frame"]), {})[int(r["tile"])] = int(r["seq"])
    return frames


def skewed_frames(rows, tiles):
    """Frames where the tiles did not all draw the same camera, or some tile is missing."""
    bad = []
    for frame, seqs in sorted(seqs_by_frame(rows).items()):
        if len(seqs) != tiles or len(set(seqs.values())) != 1:
            bad.append((frame, seqs))
    return bad


def differing_pixels(a, b):
    """{threshold: pixels over it} for the thresholds 0.003 (any step) and 0.05, by idiff."""
    diff = subprocess.run(["idiff", "-warn", "0.003", "-fail", "0.05", "-failpercent", "0", "-warnpercent", "0",
                           a, b], capture_output=True, text=True)
    print(diff.stdout)
    # With zero percentages idiff prints "N pixels (P%) over T" for each
    # threshold that some pixel exceeds, and only PASS when none does.
    over = {}
    for line in diff.stdout.splitlines():
        words = line.split()
        if len(words) >= 5 and words[1] == "pixels" and words[3] == "over":
            over[float(words[4])] = int(words[0])
    check("PASS" in diff.stdout or over, "idiff compared %s and %s" % (a, b))
    over.setdefault(0.003, 0)
    over.setdefault(0.05, 0)
    return over


def seam_strips(image, name, out, wall_w, wall_h):
    """The 8-pixel strips across the vertical and the horizontal seam of a
    2x2 wall image, written into `out`: ((seam, file, pixels), ...)."""
    vertical, horizontal = os.path.join(out, name + "_vertical.png"), os.path.join(out, name + "_horizontal.png")
    cmd = ["oiiotool", image, "--dup", "--cut", "8x%d+%d+0" % (wall_h, wall_w // 2 - 4), "-o", vertical, "--pop",
           "--cut", "%dx8+0+%d" % (wall_w, wall_h // 2 - 4), "-o", horizontal]
    check(subprocess.run(cmd).returncode == 0, "seam strips cut out of " + os.path.basename(image))
    return (("vertical", vertical, 8 * wall_h), ("horizontal", horizontal, 8 * wall_w))


def within_stitching(a, b, pixels, big_floor, what):
    """Whether b is image a within the stitching tolerance of test_stitching.py
    (0.2% of pixels a step or more, 0.02% by more than 0.05); at least
    big_floor pixels may differ by more than 0.05."""
    over = differing_pixels(a, b)
    any_share = over[0.003] / pixels
    print("%s: %d of %d pixels differ (%.4f%%), %d by more than 0.05" % (what, over[0.003], pixels,
                                                                        100 * any_share, over[0.05]))
    return any_share <= 0.002 and over[0.05] <= max(0.0002 * pixels, big_floor)


def tmpdir(name):
    path = os.path.join(BUILD, "test-output", name)
    subprocess.run(["rm", "-rf", path], check=True)
    os.makedirs(path)
    return path


def build_dataset(out, source, name):
    """Builds generated input `source` (e.g. plant:60000:1) into out/name with
    leaves of at most 1500 triangles; returns the dataset directory."""
    dataset = os.path.join(out, name)
    cmd = [os.path.join(BIN, "tessera-build"), source, "-o", dataset, "--max-triangles-per-leaf", "1500"]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode == 0, "dataset built from " + source)
    return dataset


def shared_dataset(source, name, *options):
    """A dataset built by tessera-build from `source` with `options`, shared by
    the tests that draw the same one (ooc_memory and ooc_memory_embree):
    built once into test-output/datasets/, under a name that holds the
    builder binary's and the arguments' hash, so that a new builder or other
    options build again. Built under a temporary name and renamed, so that a
    test stopped mid-build leaves nothing another would take for whole."""
    import hashlib
    builder = os.path.join(BIN, "tessera-build")
    key = hashlib.sha256()
    with open(builder, "rb") as f:
        key.update(f.read())
    key.update(repr((source, options)).encode())
    folder = os.path.join(BUILD, "test-output", "datasets")
    os.makedirs(folder, exist_ok=True)
    dataset = os.path.join(folder, "%s-%s.tess" % (name, key.hexdigest()[:16]))
    if os.path.exists(dataset):
        print("dataset %s: built before by this tessera-build, reused" % dataset, flush=True)
        return dataset
    partial = dataset + ".partial-%d" % os.getpid()
    cmd = [builder, source, "-o", partial, *options]
    print("+ " + " ".join(cmd), flush=True)
    check(subprocess.run(cmd, stdout=subprocess.DEVNULL).returncode == 0, "dataset built from " + source)
    os.rename(partial, dataset)
    return dataset


def path_keys(path):
    """The keyframes of a camera path file, each as its list of fields."""
    return [line.split() for line in open(path) if line.strip() and not line.startswith("#")]


def write_held_path(path, keys, comment):
    """A camera path with key i of `keys` (path_keys rows) at time i seconds,
    so that frame i of a 1 Hz playback is exactly that camera."""
    with open(path, "w") as f:
        f.write("# time_s eye target up fov: %s\n" % comment)
        for i, key in enumerate(keys):
            f.write("%d %s\n" % (i, " ".join(key[1:])))


def play_captured(out, wall, path, frames, *server_args):
    """Plays camera path `path` at 1 Hz on 4 headless tile servers started with
    `server_args`, capturing `frames` into `out`; returns the servers' log."""
    port = free_port()
    log_path = os.path.join(out, "servers.log")
    with open(log_path, "w") as log:
        client = start_client(port, wall, out, "--path", path, "--rate", "1", "--capture-frames",
                              ",".join(map(str, frames)), "--mosaic-every", "0")
        servers = start_servers(port, wall, 4, *server_args, "--capture-dir", out, log=log)
        check(wait(client, 300, "client") == 0, "client finished")
        check(wait(servers, 60, "servers") == 0, "servers exited")
    text = open(log_path).read()
    print(text)
    return text
