"""Process helpers shared by the benchmarks (bench/), the load test
(scripts/load_test.sh) and the integration tests (tests/integration/): stop a
process group, and find the tessera-server ranks of one mpiexec job by a tag
set in their environment."""

import os
import signal
import subprocess


def stop_group(proc):
    """SIGTERM to the process group `proc` leads (started with
    start_new_session=True), SIGKILL after 10 s; waits for `proc`."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except (ProcessLookupError, PermissionError):
        proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


def tagged_servers(variable, tag):
    """{rank: pid} of the live tessera-server processes whose environment sets
    `variable` to `tag` (the rank from MPICH's PMI_RANK). Zombies are left
    out: they hold nothing, and their parent reaps them."""
    found = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open("/proc/%s/cmdline" % entry, "rb") as f:
                if b"tessera-server" not in f.read().split(b"\0")[0]:
                    continue
            with open("/proc/%s/environ" % entry, "rb") as f:
                env = dict(v.split(b"=", 1) for v in f.read().split(b"\0") if b"=" in v)
            with open("/proc/%s/stat" % entry) as f:
                if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                    continue
        except OSError:
            continue
        if env.get(variable.encode()) == tag.encode():
            found[int(env.get(b"PMI_RANK", b"-1"))] = int(entry)
    return found
