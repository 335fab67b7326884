"""Server faults in the middle of a path, one client throughout, and the wall
comes back each time on the same port:

  1. job A: tile 2's rank is killed (SIGKILL). mpiexec.mpich then kills the
     other ranks itself ("BAD TERMINATION ... CLEANING UP"; it does so even
     with -disable-auto-cleanup, checked here by hand), so every tile leaves.
     The client keeps listening, says every tile is gone and how to start
     the servers again, and writes outage_1.png with tile 2 marked;
  2. job B: tile 1's link is cut (its socket destroyed with `ss -K`). Only
     tile 1 leaves; outage_2.png marks it (red frame over its last picture)
     while the other tiles keep theirs unmarked; its server reconnects on
     its own and the wall goes on in the same server run;
  3. job B, --peer-timeout 5: tile 3's rank hangs (SIGSTOP). The other
     ranks wait at the frame barrier, give up after 5 s with a message and
     exit; mpiexec then kills the hung rank: nothing is left behind;
  4. job C finishes the path. The client exits 0; its summary counts 3
     outages and 3 server runs (the cut link is not a restart); every camera
     of the path was drawn by all tiles in one frame, no frame mixes
     cameras, and no server process of any job is left.

Part 2 needs `ss` (iproute2, installed by scripts/setup.sh) and the right to
destroy a socket (CAP_NET_ADMIN and a kernel with CONFIG_INET_DIAG_DESTROY).
Without them the other parts still run and are checked, and the test then
exits with CTest's skip code 77, saying why part 2 did not run: it is
reported as skipped, not passed."""

import os
import shutil
import signal
import subprocess
import time
import uuid
from harness import *

wall = config("wall_2x2_small.json")
path = config("paths/plant_orbit.path")
scene = ["--triangles", "20000"]
FRAMES = 150


def start_job(port, tag, log, *extra_server_args, launcher_args=()):
    """Servers under mpiexec, every process marked with TESSERA_FAULT_JOB=tag
    in its environment (hydra passes it on), so that leftovers can be found
    whoever their parent is by then."""
    cmd = [MPIEXEC, *launcher_args, "-n", "4", os.path.join(BIN, "tessera-server"), "--wall", wall,
           "--client", "127.0.0.1:%d" % port, *scene, *extra_server_args]
    print("+ " + " ".join(cmd), flush=True)
    env = dict(os.environ, LP_NUM_THREADS="1", TESSERA_FAULT_JOB=tag)
    return started(subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True))


def job_servers(tag):
    """{rank: pid} of the live tessera-server processes of the job marked `tag`."""
    return tagged_servers("TESSERA_FAULT_JOB", tag)


def wait_until(condition, timeout, what):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.2)
    fail("%s: not within %d s" % (what, timeout))


def rows_now(out):
    try:
        return len(read_stats(out))
    except (FileNotFoundError, StopIteration):
        return 0


def client_log():
    with open(client_log_path) as f:
        return f.read()


def read_ppm(png):
    """(width, height, bytes) of `png`, converted by oiiotool to binary PPM."""
    ppm = png + ".ppm"
    subprocess.run(["oiiotool", png, "-o", ppm], check=True)
    with open(ppm, "rb") as f:
        data = f.read()
    fields, pos = [], 0
    while len(fields) < 4:  # P6 width height maxval, whitespace separated
        while data[pos:pos + 1].isspace():
            pos += 1
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    check(fields[0] == b"P6" and fields[3] == b"255", "%s converts to an 8-bit PPM" % png)
    return int(fields[1]), int(fields[2]), data[pos + 1:]


def pixel(image, x, y):
    w, _, data = image
    i = (y * w + x) * 3
    return tuple(data[i:i + 3])


def cell_marks(png):
    """{tile: (red frame?, picture inside?)} of a 2x2 mosaic without bezels."""
    image = read_ppm(png)
    w, h, _ = image
    cw, ch = w // 2, h // 2
    red = (220, 40, 40)
    marks = {}
    for tile in range(4):
        x0, y0 = (tile % 2) * cw, (tile // 2) * ch
        # Left and right edge at three quarters of the height, bottom edge in
        # the middle: clear of the label band at the top left.
        edges = [pixel(image, x0 + 1, y0 + 3 * ch // 4), pixel(image, x0 + cw - 2, y0 + 3 * ch // 4),
                 pixel(image, x0 + cw // 2, y0 + ch - 2)]
        # Below the label band, inside the frame: a cell without a picture
        # would be one flat colour.
        inside = {pixel(image, x0 + cw * i // 16, y0 + ch * j // 32) for i in range(1, 16) for j in range(12, 30)}
        marks[tile] = (all(e == red for e in edges), len(inside) > 8)
    return marks


out = tmpdir("faults_server_death")
client_log_path = os.path.join(out, "client.log")
port = free_port()
client_log_file = open(client_log_path, "w")
client = start_client(port, wall, out, "--path", path, "--frames", str(FRAMES), "--connect-timeout", "120",
                      "--reconnect-timeout", "120", "--stall-timeout", "60", log=client_log_file)
tags = ["%s-%s" % (name, uuid.uuid4().hex[:8]) for name in "ABC"]
logs = [open(os.path.join(out, "servers_%s.log" % name), "w") for name in "ABC"]

try:
    # 1. Job A; tile 2's rank is killed after 20 frames.
    job_a = start_job(port, tags[0], logs[0])
    wait_until(lambda: rows_now(out) >= 4 * 20, 180, "job A drew 20 frames")
    ranks = job_servers(tags[0])
    check(sorted(ranks) == [0, 1, 2, 3], "job A runs ranks 0..3 (pids %s)" % ranks)
    os.kill(ranks[2], signal.SIGKILL)
    print("killed rank 2 (pid %d) of job A" % ranks[2], flush=True)
    wait_until(lambda: job_a.poll() is not None, 30, "mpiexec of job A exits after the kill")
    wait_until(lambda: not job_servers(tags[0]), 10, "no server process of job A remains")
    check(True, "mpiexec killed the other ranks of job A; none is left (exit status %d)" % job_a.returncode)
    wait_until(lambda: "every tile is gone" in client_log(), 20, "the client says every tile is gone")
    wait_until(lambda: os.path.exists(os.path.join(out, "outage_1.png")), 20, "outage_1.png written")
    time.sleep(3)
    check(client.poll() is None, "the client keeps waiting for the servers (no exit, no crash)")
    text = client_log()
    check("tile 2 (column 0, row 1) left the wall" in text, "the client names the tile that left first")
    check("start them with mpiexec -n 4 tessera-server" in text, "the client says how to start the servers again")
    marks = cell_marks(os.path.join(out, "outage_1.png"))
    print("outage_1.png (red frame, picture) per tile: %s" % marks)
    check(marks[2] == (True, True) and all(m[1] for m in marks.values()),
          "outage_1.png: tile 2 is marked missing over its last picture; every tile keeps its picture")

    # 2. Job B; tile 1's link is cut.
    rows_before = rows_now(out)
    job_b = start_job(port, tags[1], logs[1], "--peer-timeout", "5")
    wait_until(lambda: rows_now(out) >= rows_before + 4 * 15, 180, "the wall resumed with job B (15 frames)")
    check("every tile is back" in client_log(), "the client says the wall resumes")
    ranks = job_servers(tags[1])
    check(sorted(ranks) == [0, 1, 2, 3], "job B runs ranks 0..3")
    cut_link = shutil.which("ss") is not None
    not_cut = None if cut_link else "no `ss` (iproute2; scripts/setup.sh installs it) to cut a link with"
    if cut_link:
        def tile1_links():
            sockets = subprocess.run(["ss", "-tnpH", "dst", "127.0.0.1:%d" % port], capture_output=True,
                                     text=True).stdout
            return [line.split()[3] for line in sockets.splitlines() if "pid=%d," % ranks[1] in line]
        local = tile1_links()
        check(len(local) == 1, "tile 1's link found: %s" % local)
        log_before = len(client_log())
        rows_before = rows_now(out)
        killed = subprocess.run(["ss", "-K", "src", "127.0.0.1", "sport", "=", ":" + local[0].rsplit(":", 1)[1]],
                                capture_output=True, text=True)
        # Without CAP_NET_ADMIN or the kernel's socket destroy, ss -K leaves
        # the socket as it was (and may still exit 0): nothing was cut.
        if local[0] in tile1_links():
            cut_link = False
            not_cut = "`ss -K` could not destroy tile 1's socket (status %d, %s): no CAP_NET_ADMIN, or a kernel " \
                      "without CONFIG_INET_DIAG_DESTROY" % (killed.returncode, killed.stderr.strip() or "no message")
            print("part 2 left out: " + not_cut, flush=True)
    if cut_link:
        wait_until(lambda: any("tile 1 (column 1, row 0) left the wall" in line and "3 of 4 tiles connected" in line
                               for line in client_log()[log_before:].splitlines()),
                   20, "the client sees tile 1 leave while 3 tiles stay connected")
        wait_until(lambda: os.path.exists(os.path.join(out, "outage_2.png")), 20, "outage_2.png written")
        marks = cell_marks(os.path.join(out, "outage_2.png"))
        print("outage_2.png (red frame, picture) per tile: %s" % marks)
        check(marks[1] == (True, True), "outage_2.png: tile 1 is marked missing over its last picture")
        check(all(marks[t] == (False, True) for t in (0, 2, 3)), "outage_2.png: the other tiles show their pictures, unmarked")
        wait_until(lambda: "tile 1 (column 1, row 0) is back" in client_log()[log_before:], 20,
                   "tile 1's server reconnects by itself")
        wait_until(lambda: rows_now(out) >= rows_before + 4 * 10, 120, "the wall goes on after the cut link")
        check("new server run" not in client_log()[log_before:], "a reconnected link is not taken for a restart")

    # 3. Job B: tile 3's rank hangs.
    ranks = job_servers(tags[1])
    log_before = len(client_log())
    os.kill(ranks[3], signal.SIGSTOP)
    print("stopped rank 3 (pid %d) of job B" % ranks[3], flush=True)
    time.sleep(2)
    check(job_servers(tags[1]).keys() == {0, 1, 2, 3} and "left the wall" not in client_log()[log_before:],
          "for 2 s the other ranks wait at the barrier, connected")
    wait_until(lambda: not job_servers(tags[1]), 30,
               "the waiting ranks of job B exit by --peer-timeout and mpiexec kills the hung one")
    check(True, "no server process of job B remains")
    wait_until(lambda: job_b.poll() is not None, 20, "mpiexec of job B exits")
    logs[1].flush()
    with open(os.path.join(out, "servers_B.log")) as f:
        text_b = f.read()
    # The hung rank stops the others either in the frame collective or while
    # they wait for it to share the agreed camera; either way --peer-timeout.
    check(text_b.count("within 5 s (--peer-timeout)") == 3,
          "each of the 3 waiting ranks of job B said why it exits")

    # 4. Job C finishes the path.
    job_c = start_job(port, tags[2], logs[2])
    check(wait(client, 300, "client") == 0, "the client played the rest of the path with job C and exited 0")
    check(wait(job_c, 60, "job C") == 0, "job C exited on the quit message")
    wait_until(lambda: not job_servers(tags[2]), 10, "no server process of job C remains")
finally:
    for job_tag in tags:
        for pid in job_servers(job_tag).values():
            os.kill(pid, signal.SIGKILL)
    client.poll() is None and client.kill()

summary = read_summary(out)
print(json.dumps(summary["faults"], indent=1))
check(summary["status"] == "ok", "summary status ok")
check(summary["faults"]["server_runs"] == 3, "the summary counts 3 server runs")
check(summary["faults"]["outages"] == 2 + cut_link, "the summary counts %d outages" % (2 + cut_link))
lost = {t["tile"]: t["disconnects"] for t in summary["faults"]["tiles"]}
check(lost == {0: 2, 1: 2 + cut_link, 2: 2, 3: 2}, "the summary lists the tiles that left and how often: %s" % lost)
summary_text = open(os.path.join(out, "summary.txt")).read()
check("tiles lost" in summary_text and "3 server runs" in summary_text, "summary.txt reports the outages")

rows = read_stats(out)
by_frame = {}
for r in rows:
    by_frame.setdefault(int(r["frame"]), {})[int(r["tile"])] = int(r["seq"])
mixed = [f for f, seqs in by_frame.items() if len(set(seqs.values())) != 1]
partial = [f for f, seqs in by_frame.items() if len(seqs) != 4]
print("frames %d, partial (a rank died before reporting it) %s" % (len(by_frame), partial))
check(not mixed, "no frame mixes cameras, across all three server runs")
check(len(partial) <= 2, "at most one partly reported frame per lost server run")
complete_seqs = {list(seqs.values())[0] for seqs in by_frame.values() if len(seqs) == 4}
check(set(range(1, FRAMES + 1)) <= complete_seqs, "every camera of the path was drawn by all 4 tiles in one frame")
frames = sorted(by_frame)
# A dead run's last thumbnail may name a frame whose stats never came: the
# next run starts after it, a gap of one frame per kill at most.
check(frames[0] == 0 and frames[-1] + 1 - len(frames) <= 2, "wall frame numbers keep growing over the restarts")
if not_cut is not None:
    print("SKIP: parts 1, 3 and 4 passed, but part 2 (a cut link) did not run: %s" % not_cut, flush=True)
    sys.exit(77)
