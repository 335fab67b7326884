#!/usr/bin/env python3
"""scripts/check_includes.py on small trees of its own: a file that includes
a header of a library its target does not link (directly, through a PRIVATE
dependency of a dependency, or an external header) must be reported; the same
trees with the include allowed must pass. Then the rule on this tree."""
import os
import subprocess
import sys
import tempfile

ROOT = os.environ.get("TESSERA_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CHECK = os.path.join(ROOT, "scripts", "check_includes.py")

CMAKE = {
    "CMakeLists.txt": "add_subdirectory(low)\nadd_subdirectory(mid)\nadd_subdirectory(top)\n",
    "low/CMakeLists.txt": "add_library(t_low STATIC low.cpp)\n",
    "mid/CMakeLists.txt": "add_library(t_mid STATIC mid.cpp)\ntarget_link_libraries(t_mid PRIVATE t_low)\n",
    "top/CMakeLists.txt": "add_library(t_top STATIC top.cpp)\ntarget_link_libraries(t_top PUBLIC t_mid MPI::MPI_CXX)\n",
}
BASE = {
    "low/low.h": "#pragma once\n",
    "low/low.cpp": '#include "low/low.h"\n',
    "mid/mid.h": "#pragma once\n",
    "mid/mid.cpp": '#include "mid/mid.h"\n#include "low/low.h"\n',
    "top/top.h": '#pragma once\n#include "mid/mid.h"\n',
    "top/top.cpp": '#include "top/top.h"\n#include <mpi.h>\n',
}
# (what is changed, the lines the check must print)
BROKEN = [
    ({"low/low.cpp": '#include "mid/mid.h"\n'}, ["low/low.cpp:1: includes mid/mid.h of t_mid, which t_low does not link"]),
    ({"top/top.cpp": '#include "low/low.h"\n'}, ["top/top.cpp:1: includes low/low.h of t_low, which t_top does not link"]),
    ({"mid/mid.h": "#pragma once\n#include <mpi.h>\n"}, ["mid/mid.h:2: includes <mpi.h> of MPI::MPI_CXX, which t_mid does not link"]),
    ({"top/extra.cpp": "int x;\n"}, ["top/extra.cpp: is compiled by no target"]),
]


def run_check(files):
    with tempfile.TemporaryDirectory() as d:
        for name, text in {**CMAKE, **files}.items():
            os.makedirs(os.path.join(d, os.path.dirname(name)), exist_ok=True)
            with open(os.path.join(d, name), "w") as f:
                f.write(text)
        subprocess.run(["git", "init", "-q", d], check=True)
        subprocess.run(["git", "-C", d, "add", "-A"], check=True)
        r = subprocess.run([sys.executable, CHECK, "--root", d], capture_output=True, text=True)
        return r.returncode, r.stdout


def main():
    failures = 0
    code, out = run_check(BASE)
    if code != 0:
        print(f"FAIL: the allowed tree was refused:\n{out}")
        failures += 1
    for change, expected in BROKEN:
        code, out = run_check({**BASE, **change})
        missing = [e for e in expected if e not in out]
        if code != 1 or missing:
            print(f"FAIL: {sorted(change)}: exit {code}, expected lines missing {missing}:\n{out}")
            failures += 1
    tree = subprocess.run([sys.executable, CHECK, "--root", ROOT], capture_output=True, text=True)
    if tree.returncode != 0:
        print(tree.stdout)
        print("FAIL: this tree breaks its include rule (above)")
        failures += 1
    print(f"{1 + len(BROKEN)} small trees and this one checked, {failures} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
