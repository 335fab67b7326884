#!/usr/bin/env bash
# Load test of a running wall: the headless client streams cameras at 1 kHz
# (--pace realtime; the wall draws the newest) to 8 tile servers on this
# machine, each sending a thumbnail of every frame it draws, for 10 minutes.
# Every second the resident memory (VmRSS) of the client and of every server
# rank is sampled from /proc. Then it checks:
#
#   memory   every process's RSS grows by less than --max-growth-mib (8 MiB)
#            over the second half of the run (median of the first 5% of the
#            second half against the median of its last 5%);
#   cameras  invariant 2 (all tiles of a frame drew one camera), and no frame
#            shows a camera older than the barrier allows: a frame draws the
#            newest camera every tile held when it began (at the collective
#            that closed the frame before), so when its statistics reach the
#            client, a newer camera cannot have been out for longer than the
#            frame itself plus the barrier wait before it. stats.csv's
#            stale_ms (the client's clock: row received minus the send time
#            of camera seq+1) must stay under frame_ms + the previous
#            frame's longest barrier_ms + --slack-ms (100: loopback latency
#            and scheduling on a loaded machine);
#   the run  the client exits 0, the servers quit, no frame misses a tile.
#
#   scripts/load_test.sh                 # 8 ranks, 10 minutes, 1 kHz
#   scripts/load_test.sh --short         # the CI mode: 8 ranks, 60 s
#   scripts/load_test.sh --ranks 4 --seconds 120 --rate 500 --out out/load4
#
# Writes into --out (default out/load): rss.csv (t_s,process,pid,rss_kib),
# stats.csv and summary.{txt,json} of the client, servers.log, client.log and
# load_report.txt (the figures and each check). Exit status 0 when every
# check passes, 1 otherwise.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${TESSERA_BUILD_DIR:-$root/build}

ranks=8
seconds=600
rate=1000
out=$root/out/load
max_growth_mib=8
slack_ms=100
triangles=20000
no_build=0

usage() {
  cat <<USAGE
Usage: scripts/load_test.sh [options]
  --short             CI mode: 60 s (with --ranks, --rate as given)
  --ranks N           tile servers, one per tile of a generated wall of 320x256 tiles (default 8: 4x2)
  --seconds S         length of the camera stream (default 600)
  --rate HZ           cameras per second (default 1000)
  --triangles N       triangles of the built-in plant scene (default 20000)
  --max-growth-mib X  largest RSS growth of any process over the second half (default 8)
  --slack-ms MS       allowance over the barrier's bound on a frame's camera (default 100)
  --out DIR           output folder (default out/load)
  --no-build          use the binaries in \$TESSERA_BUILD_DIR (default build/) as they are
USAGE
}

while (($#)); do
  case $1 in
    --short) seconds=60; shift ;;
    --ranks) ranks=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --rate) rate=$2; shift 2 ;;
    --triangles) triangles=$2; shift 2 ;;
    --max-growth-mib) max_growth_mib=$2; shift 2 ;;
    --slack-ms) slack_ms=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --no-build) no_build=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "load_test.sh: unknown option $1" >&2; usage >&2; exit 1 ;;
  esac
done

((no_build)) || "$root/scripts/build.sh" >/dev/null
mpiexec=${TESSERA_MPIEXEC:-$(sed -n 's/^TESSERA_MPIEXEC:INTERNAL=//p' "$build/CMakeCache.txt" 2>/dev/null)}
mpiexec=${mpiexec:-mpiexec.mpich}
mkdir -p "$out"
rm -f "$out"/rss.csv "$out"/stats.csv "$out"/summary.* "$out"/load_report.txt "$out"/mosaic_*.png

export PYTHONPATH="$root/scripts${PYTHONPATH:+:$PYTHONPATH}"  # procs.py
exec python3 - "$build" "$mpiexec" "$out" "$ranks" "$seconds" "$rate" "$triangles" "$max_growth_mib" \
  "$slack_ms" <<'PY'
import csv, json, math, os, signal, socket, subprocess, sys, time, uuid

import procs

build, mpiexec, out = sys.argv[1:4]
ranks, seconds, rate, triangles = int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6]), int(sys.argv[7])
max_growth_mib, slack_ms = float(sys.argv[8]), float(sys.argv[9])
report_lines = []


def report(line):
    print(line, flush=True)
    report_lines.append(line)


# The kernel's TCP counters (the whole machine's, from /proc/net/snmp and
# /proc/net/netstat) that tell a camera held up in TCP from one waiting for a
# CPU: receive windows closed to zero, segments dropped for a full receive
# queue, retransmissions and retransmission timeouts.
TCP_COUNTERS = (("TcpExt", "TCPToZeroWindowAdv"), ("TcpExt", "TCPRcvQDrop"), ("Tcp", "RetransSegs"),
                ("TcpExt", "TCPTimeouts"))


def tcp_counters():
    values = {}
    for name in ("/proc/net/snmp", "/proc/net/netstat"):
        try:
            with open(name) as f:
                lines = f.read().splitlines()
        except OSError:
            continue
        for header, row in zip(lines[::2], lines[1::2]):
            prefix, keys = header.split(":", 1)
            for key, value in zip(keys.split(), row.split(":", 1)[1].split()):
                values[(prefix, key)] = int(value)
    return values


# A wall of `ranks` 320x256 tiles, two rows when the count is even.
rows = 2 if ranks % 2 == 0 and ranks > 1 else 1
columns = ranks // rows
wall_path = os.path.join(out, "wall.json")
with open(wall_path, "w") as f:
    json.dump({"name": "%dx%d load-test wall of 320x256 tiles" % (columns, rows),
               "wall": {"bottom_left_m": [-0.4 * columns, 0.0, 0.0], "bottom_right_m": [0.4 * columns, 0.0, 0.0],
                        "top_left_m": [-0.4 * columns, 0.64 * rows, 0.0], "columns": columns, "rows": rows,
                        "tile_pixels": [320, 256]}}, f, indent=1)
# An orbit around the plant, a full turn every 12 s, keyframes every second.
path_file = os.path.join(out, "orbit.path")
with open(path_file, "w") as f:
    f.write("# generated by scripts/load_test.sh: an orbit of the built-in plant\n")
    for k in range(int(seconds) + 3):
        a = 2 * math.pi * k / 12.0 - 0.75 * math.pi
        f.write("%d %.3f %.3f 65 0 0 8 0 0 1 50\n" % (k, 190 * math.cos(a), 190 * math.sin(a)))

with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
frames = int(seconds * rate)
tag = "load-" + uuid.uuid4().hex[:8]
client_log = open(os.path.join(out, "client.log"), "w")
servers_log = open(os.path.join(out, "servers.log"), "w")
client_cmd = [os.path.join(build, "bin", "tessera-client"), "--wall", wall_path, "--port", str(port), "--out", out,
              "--path", path_file, "--rate", str(rate), "--frames", str(frames), "--pace", "realtime",
              "--mosaic-every", "2000", "--stall-timeout", "120", "--summary-json", os.path.join(out, "summary.json")]
server_cmd = [mpiexec, "-n", str(ranks), os.path.join(build, "bin", "tessera-server"), "--wall", wall_path,
              "--client", "127.0.0.1:%d" % port, "--triangles", str(triangles), "--thumb-factor", "4", "--quiet"]
report("load test: %d ranks (%dx%d wall), %g s of cameras at %g Hz (%d cameras), thumbnails of every frame"
       % (ranks, columns, rows, seconds, rate, frames))
print("+ " + " ".join(client_cmd), flush=True)
client = subprocess.Popen(client_cmd, stdout=client_log, stderr=subprocess.STDOUT)
print("+ " + " ".join(server_cmd), flush=True)
servers = subprocess.Popen(server_cmd, stdout=servers_log, stderr=subprocess.STDOUT, start_new_session=True,
                           env=dict(os.environ, LP_NUM_THREADS="1", TESSERA_LOAD_TEST=tag))


def rss_kib(pid):
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


samples = {}  # process name -> [(t_s, rss_kib)]
pids = {"client": client.pid}
rss_file = open(os.path.join(out, "rss.csv"), "w")
rss_file.write("t_s,process,pid,rss_kib\n")
tcp_before = tcp_counters()
start = time.time()
next_sample = start
try:
    while client.poll() is None:
        if servers.poll() is not None:
            report("FAIL: the servers exited (status %d) before the client finished" % servers.returncode)
            break
        if len(pids) < ranks + 1:
            for rank, pid in procs.tagged_servers("TESSERA_LOAD_TEST", tag).items():
                pids.setdefault("server%d" % rank, pid)
        t = time.time() - start
        for name, pid in sorted(pids.items()):
            value = rss_kib(pid)
            if value is not None:
                samples.setdefault(name, []).append((t, value))
                rss_file.write("%.1f,%s,%d,%d\n" % (t, name, pid, value))
        rss_file.flush()
        next_sample += 1.0
        time.sleep(max(0.0, next_sample - time.time()))
        if t > seconds + 600:
            report("FAIL: the client did not finish within 10 minutes of the end of its path")
            break
finally:
    if client.poll() is None:
        client.kill()
    try:
        servers.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(servers.pid, signal.SIGKILL)
        servers.wait()
rss_file.close()
client_status = client.wait()
tcp_after = tcp_counters()

ok = True


def check(condition, message):
    global ok
    ok = ok and condition
    report(("ok: " if condition else "FAIL: ") + message)


check(client_status == 0, "the client played the whole stream and exited 0 (status %d)" % client_status)
check(servers.returncode == 0, "the servers quit when told (status %d)" % servers.returncode)
check(len(samples) == ranks + 1, "RSS sampled for the client and %d server ranks (%d processes found)"
      % (ranks, len(samples)))


def median(values):
    values = sorted(values)
    return values[len(values) // 2] if values else float("nan")


# Memory: the second half of the camera stream (t from start of playback).
report("RSS per process, MiB: first sample, at the half, at the end, max; growth over the second half")
t_end = max((s[-1][0] for s in samples.values()), default=0.0)
half, window = t_end / 2, max(3.0, 0.05 * t_end)
for name, series in sorted(samples.items(), key=lambda kv: (kv[0] != "client", len(kv[0]), kv[0])):
    first = series[0][1] / 1024
    at_half = median([v for t, v in series if half <= t <= half + window]) / 1024
    at_end = median([v for t, v in series if t >= t_end - window]) / 1024
    peak = max(v for _, v in series) / 1024
    growth = at_end - at_half
    report("  %-9s %7.1f %7.1f %7.1f %7.1f   %+6.2f" % (name, first, at_half, at_end, peak, growth))
    check(growth < max_growth_mib, "%s: RSS grows %.2f MiB over the second half (< %g MiB)"
          % (name, growth, max_growth_mib))

# Cameras.
stats_rows = []
with open(os.path.join(out, "stats.csv"), newline="") as f:
    stats_rows = list(csv.DictReader(f))
by_frame = {}
for r in stats_rows:
    by_frame.setdefault(int(r["frame"]), []).append(r)
mixed = [f for f, rs in by_frame.items() if len({r["seq"] for r in rs}) != 1]
partial = [f for f, rs in by_frame.items() if len(rs) != ranks]
check(bool(by_frame), "%d frames drawn, %d stats rows" % (len(by_frame), len(stats_rows)))
check(not mixed, "invariant 2: no frame mixes cameras (%d do)" % len(mixed))
check(not partial, "every frame was reported by all %d tiles (%d were not)" % (ranks, len(partial)))
over, worst_margin, worst_stale, drawn_seqs = [], -1e9, 0.0, set()
previous_barrier = 0.0
for f in sorted(by_frame):
    rs = by_frame[f]
    drawn_seqs.add(int(rs[0]["seq"]))
    for r in rs:
        stale = float(r["stale_ms"])
        bound = float(r["frame_ms"]) + previous_barrier + slack_ms
        worst_stale = max(worst_stale, stale)
        worst_margin = max(worst_margin, stale - bound + slack_ms)
        if stale > bound:
            over.append((f, int(r["tile"]), stale, bound))
    previous_barrier = max(float(r["barrier_ms"]) for r in rs)
frame_ms = [max(float(r["frame_ms"]) for r in rs) for rs in by_frame.values()]
ages = [float(r["camera_age_ms"]) for r in stats_rows if float(r["camera_age_ms"]) >= 0]
report("frames %d (%.1f per second), median frame %.1f ms; cameras drawn %d of %d sent; camera age at report "
       "median %.1f ms, max %.1f ms; stale_ms max %.1f ms, at most %.1f ms over frame_ms + previous barrier"
       % (len(by_frame), len(by_frame) / max(t_end, 1e-9), median(frame_ms), len(drawn_seqs), frames,
          median(ages), max(ages, default=0.0), worst_stale, worst_margin))
tcp_delta = []
for counter in TCP_COUNTERS:
    known = counter in tcp_before and counter in tcp_after
    tcp_delta.append("%s %s" % (counter[1], tcp_after[counter] - tcp_before[counter] if known else "n/a"))
report("kernel TCP counters over the run (whole machine): " + ", ".join(tcp_delta))
check(not over, "no frame shows a camera older than the barrier allows (stale_ms <= frame_ms + previous "
      "barrier wait + %g ms): %d rows over%s" % (slack_ms, len(over), (", first %s" % over[:3]) if over else ""))

with open(os.path.join(out, "load_report.txt"), "w") as f:
    f.write("\n".join(report_lines) + "\n")
print("load_test.sh: %s; report in %s" % ("passed" if ok else "FAILED", os.path.join(out, "load_report.txt")))
sys.exit(0 if ok else 1)
PY
