"""Bad starts are refused with messages that name what is wrong:
  - a rank count that does not match the wall's tile count;
  - a wall file with a bad field;
  - a client whose tiles never connect (names the missing tiles);
  - a ray-traced tile (--renderer embree) on a directory that holds no
    dataset: every rank exits with 1 after its tile said which file is missing."""

import os
import subprocess
from harness import *

wall = config("wall_2x2_small.json")
port = free_port()

r = subprocess.run([MPIEXEC, "-n", "2", os.path.join(BIN, "tessera-server"), "--wall", wall,
                    "--client", "127.0.0.1:%d" % port, "--triangles", "20000"],
                   capture_output=True, text=True, timeout=120)
print(r.stderr)
check(r.returncode != 0, "2 ranks for a 4-tile wall: refused")
check("has 4 tiles but 2 MPI ranks were started" in r.stderr and "mpiexec -n 4" in r.stderr,
      "the message names the tile count and the fix")

bad = os.path.join(tmpdir("refusals"), "bad_wall.json")
with open(wall) as f:
    text = f.read().replace('"rows": 2', '"rows": 0')
with open(bad, "w") as f:
    f.write(text)
r = subprocess.run([MPIEXEC, "-n", "4", os.path.join(BIN, "tessera-server"), "--wall", bad,
                    "--client", "127.0.0.1:%d" % port], capture_output=True, text=True, timeout=120)
print(r.stderr)
check(r.returncode != 0 and "wall.rows: 0 is out of range; valid 1..64" in r.stderr,
      "a bad field is refused naming the file, the field and the valid values")

out = tmpdir("refusals_client")
r = subprocess.run([os.path.join(BIN, "tessera-client"), "--wall", wall, "--port", str(port), "--out", out,
                    "--path", config("paths/plant_orbit.path"), "--connect-timeout", "2"],
                   capture_output=True, text=True, timeout=60)
print(r.stdout, r.stderr)
check(r.returncode == 2, "client without tiles exits with status 2")
check("0 (column 0, row 0)" in r.stderr + r.stdout and "3 (column 1, row 1)" in r.stderr + r.stdout,
      "the client names the missing tiles")


empty = tmpdir("refusals_dataset")
r = subprocess.run([MPIEXEC, "-n", "4", os.path.join(BIN, "tessera-server"), "--wall", wall,
                    "--client", "127.0.0.1:%d" % port, "--renderer", "embree", "--dataset", empty],
                   capture_output=True, text=True, timeout=120)
print(r.stderr)
check(r.returncode == 1, "--renderer embree --dataset EMPTY_DIR: exit status 1 (%d)" % r.returncode)
check(empty in r.stderr and "[tile 0]" in r.stderr, "the tile names the directory that holds no dataset")
check("connected to tessera-client" not in r.stderr, "stopped at start, before any tile connects")
