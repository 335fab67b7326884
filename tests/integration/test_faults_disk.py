"""The disk is full or read-only during a build: tessera-build fails with an
error naming the file and the system's reason, exits non-zero, and leaves no
dataset that looks complete (no DIR; its temporary names removed, or, where
the file system refuses even that, named as incomplete).

  1. a file-size limit (ulimit -f, RLIMIT_FSIZE) as a stand-in for a full
     disk: writes fail with EFBIG (the builder ignores SIGXFSZ). Always runs.
The others run in a private mount namespace (unshare -m) on small tmpfs
mounts. Where that is not allowed (no CAP_SYS_ADMIN, e.g. in an unprivileged
container) they cannot run: after case 1 the test exits with CTest's skip
code 77 and says why, so that it is reported as skipped, not passed:
  2. the output and spill files on a 1 MiB tmpfs: full while spilling;
  3. spill files elsewhere, the output on a 600 KiB tmpfs: full while the
     writer appends payloads;
  4. the output's file system is read-only from the start;
  5. it turns read-only in the middle of the build: a read-only tmpfs is
     mounted over the writer's temporary directory once its first pack
     exists, so the hierarchy cannot be written at the end, nor the
     temporary directory removed."""

import os
import shutil
import subprocess
from harness import *

BUILD_BIN = os.path.join(BIN, "tessera-build")
base = tmpdir("faults_disk")
INPUT = ["plant:200000:1", "--threads", "1", "--no-visibility"]


def run_build(args, shell_prefix=""):
    cmd = "%s%s %s" % (shell_prefix, BUILD_BIN, " ".join(args))
    print("+ " + cmd, flush=True)
    return subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300)


def last_lines(text, n=4):
    return "\n".join(text.strip().splitlines()[-n:])


# 1. RLIMIT_FSIZE.
out = os.path.join(base, "fsize.tess")
r = run_build([*INPUT, "-o", out], shell_prefix="ulimit -f 256; ")
print(last_lines(r.stderr))
check(r.returncode == 1, "a file-size limit fails the build with status 1 (not SIGXFSZ: %d)" % r.returncode)
check("File too large" in r.stderr and ".spill-" in r.stderr, "the error names the file and the reason")
check(not os.path.exists(out), "no dataset at the output path")
check(os.listdir(base) == [], "the temporary names were removed: %s" % os.listdir(base))

# 2-5 need a private mount namespace and tmpfs.
if shutil.which("unshare") is None:
    why = "no `unshare` (util-linux) on PATH"
else:
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs %s && umount %s" %
                            (base, base)], capture_output=True, text=True)
    why = None if probe.returncode == 0 else "`unshare -m` and tmpfs mounts are not allowed here (%s)" % \
        probe.stderr.strip()
if why is not None:
    print("SKIP: case 1 passed, but cases 2-5 did not run: %s" % why, flush=True)
    sys.exit(77)


def in_namespace(script):
    """Runs `script` (sh) in a private mount namespace; returns (status, stdout, stderr)."""
    print("+ unshare -m sh -c '%s'" % script.strip().replace("\n", "; "), flush=True)
    r = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=300)
    return r.returncode, r.stdout, r.stderr


disk = os.path.join(base, "disk")
os.makedirs(disk)

# 2. Full while spilling.
status, listing, err = in_namespace("""
mount -t tmpfs -o size=1m tmpfs {disk}
{build} {args} -o {disk}/full.tess; echo "status $?" >&2
ls -A {disk}
""".format(disk=disk, build=BUILD_BIN, args=" ".join(INPUT)))
print(last_lines(err))
check("status 1" in err and "No space left on device" in err and "full.tess.spill-" in err,
      "a disk that fills up with spill files: status 1, the error names the spill file and the reason")
check(listing.split() == [], "nothing left on the full disk: %s" % listing.split())

# 3. Full while writing payloads.
status, listing, err = in_namespace("""
mount -t tmpfs -o size=600k tmpfs {disk}
{build} {args} -o {disk}/full2.tess --spill-dir {base}/spill; echo "status $?" >&2
ls -A {disk}
""".format(disk=disk, base=base, build=BUILD_BIN, args=" ".join(INPUT)))
print(last_lines(err))
check("status 1" in err and "No space left on device" in err and "full2.tess.partial-" in err,
      "a disk that fills up with payloads: status 1, the error names the pack file and the reason")
check(listing.split() == [], "nothing left on the full disk: %s" % listing.split())
check(not os.path.exists(os.path.join(base, "spill")), "the spill directory elsewhere was removed")

# 4. Read-only from the start.
status, listing, err = in_namespace("""
mount -t tmpfs -o ro,size=1m tmpfs {disk}
{build} {args} -o {disk}/ro.tess; echo "status $?" >&2
ls -A {disk}
""".format(disk=disk, build=BUILD_BIN, args=" ".join(INPUT)))
print(last_lines(err))
check("status 1" in err and "Read-only file system" in err and "ro.tess" in err,
      "a read-only disk: status 1, the error names the path and the reason")
check(listing.split() == [], "nothing on the read-only disk: %s" % listing.split())

# 5. Read-only in the middle of the build.
status, listing, err = in_namespace("""
mount -t tmpfs -o size=64m tmpfs {disk}
{build} plant:400000:1 --threads 1 --no-visibility -o {disk}/late.tess --spill-dir {base}/spill2 2>{base}/late.err &
pid=$!
n=0
while ! ls {disk}/late.tess.partial-$pid/packs/pack_0000.tsp >/dev/null 2>&1; do
  n=$((n + 1)); [ $n -lt 2000 ] || {{ echo "no pack appeared" >&2; exit 9; }}; sleep 0.01
done
mount -t tmpfs -o ro,size=64k tmpfs {disk}/late.tess.partial-$pid
wait $pid; echo "status $?" >&2
echo "listing:"; ls -A {disk}
umount {disk}/late.tess.partial-$pid
echo "under:"; ls -A {disk}/late.tess.partial-$pid
""".format(disk=disk, base=base, build=BUILD_BIN))
err += open(os.path.join(base, "late.err")).read()
print(last_lines(err, 6))
print(listing)
check(status != 9, "the build's first pack appeared")
check("status 1" in err and "Read-only file system" in err and "late.tess.partial-" in err,
      "a disk that turns read-only: status 1, the error names the file and the reason")
names = listing.split("under:")[0].split()[1:]
under = listing.split("under:")[1].split()
check(len(names) == 1 and names[0].startswith("late.tess.partial-"),
      "no late.tess; only the temporary directory, named partial, is left: %s" % names)
check("hierarchy.tsh" not in under and "dataset.json" not in under,
      "what is left under it has no hierarchy or manifest: %s" % under)
check("could not remove %s/%s (incomplete, not a dataset)" % (disk, names[0]) in err,
      "the builder says the leftover is incomplete and must be removed by hand")
