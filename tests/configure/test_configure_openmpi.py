"""The configure step finds MPICH whatever `mpicxx` and `mpiexec` on PATH are.

Debian's /usr/bin/mpicxx, mpicc, mpirun and mpiexec turn to OpenMPI's once
openmpi-bin is installed (ParaView pulls it in). Without libopenmpi-dev that
mpicxx reports an include directory that does not exist, and a plain FindMPI
stops the configure: `Imported target "MPI::MPI_CXX" includes non-existent
path`. Here wrappers that answer FindMPI's questions as OpenMPI 4.1.4's do on
such a machine (-showme:compile, -showme:link, -showme:incdirs, -showme:libdirs,
-showme / -show; everything else goes to the compiler, as opal_wrapper does)
stand first on PATH, beside an OpenMPI-style mpirun and mpiexec, and:
  1. control: a project with nothing but find_package(MPI) and a target that
     links MPI::MPI_CXX fails to configure with that error, so the wrappers
     do reproduce the trap;
  2. Tessera's configure succeeds, says it found MPICH, and records MPICH's
     launcher (not the one on PATH) as TESSERA_MPIEXEC;
  3. with MPICH's wrappers hidden, the configure stops with a message naming
     the packages to install.
Only configure steps: no build. Needs MPICH (mpicxx.mpich) on the machine."""

import os
import shutil
import stat
import subprocess
import sys
import tempfile

SOURCE = os.environ["TESSERA_SOURCE_DIR"]
CMAKE = os.environ.get("TESSERA_CMAKE") or "cmake"
CC = os.environ.get("TESSERA_C_COMPILER") or "cc"
CXX = os.environ.get("TESSERA_CXX_COMPILER") or "c++"


def fail(message):
    print("FAIL: " + message, flush=True)
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)
    print("ok: " + message, flush=True)


def write_script(path, text):
    with open(path, "w") as f:
        f.write(text)
    os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)


def openmpi_wrappers(bin_dir, prefix):
    """Writes mpicc, mpicxx, mpic++, mpiCC, mpirun and mpiexec into bin_dir,
    answering as OpenMPI 4.1.4's do when its headers are not installed: the
    include directory they name, under `prefix`, does not exist."""
    inc = prefix + "/lib/x86_64-linux-gnu/openmpi/include"
    lib = prefix + "/lib/x86_64-linux-gnu/openmpi/lib"
    compile_flags = "-I%s -I%s/openmpi" % (inc, inc)
    # No libmpi.so without the -dev package: opal_wrapper then lists the static set.
    link_libs = "-lmpi -lopen-rte -lopen-pal -lhwloc -levent_core -levent_pthreads -lm -lz"
    for name, compiler, lang, libs in (("mpicc", CC, "C", link_libs),
                                       ("mpicxx", CXX, "C++", "-lmpi_cxx " + link_libs),
                                       ("mpic++", CXX, "C++", "-lmpi_cxx " + link_libs),
                                       ("mpiCC", CXX, "C++", "-lmpi_cxx " + link_libs)):
        write_script(os.path.join(bin_dir, name), f"""#!/bin/sh
case "$1" in
  -showme:compile) echo "{compile_flags}" ;;
  -showme:link) echo "-L{lib} {libs}" ;;
  -showme:incdirs) echo "{inc} {inc}/openmpi" ;;
  -showme:libdirs) echo "{lib}" ;;
  -showme:version) echo "$0: Open MPI 4.1.4 (Language: {lang})" ;;
  -showme|--showme|-show) echo "{compiler} {compile_flags} -L{lib} {libs}" ;;
  *) exec {compiler} "$@" ;;
esac
""")
    for name in ("mpirun", "mpiexec"):
        write_script(os.path.join(bin_dir, name), f"""#!/bin/sh
if [ "$1" = "--version" ]; then
  echo "{name} (OpenRTE) 4.1.4"
  echo
  echo "Report bugs to http://www.open-mpi.org/community/help/"
  exit 0
fi
echo "{name} (OpenRTE) 4.1.4: this stand-in starts nothing" >&2
exit 1
""")


def configure(source, build, env, *args):
    cmd = [CMAKE, "-S", source, "-B", build, "-DCMAKE_C_COMPILER=" + CC,
           "-DCMAKE_CXX_COMPILER=" + CXX, *args]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    return r.returncode, r.stdout + r.stderr


def cache_value(build, name):
    with open(os.path.join(build, "CMakeCache.txt")) as f:
        for line in f:
            if line.startswith(name + ":"):
                return line.split("=", 1)[1].strip()
    return None


if not shutil.which("mpicxx.mpich"):
    print("SKIP: MPICH's mpicxx.mpich is not installed (apt-get install mpich libmpich-dev)")
    sys.exit(77)

with tempfile.TemporaryDirectory(prefix="tessera_configure_openmpi_") as tmp:
    fake_bin = os.path.join(tmp, "bin")
    os.makedirs(fake_bin)
    openmpi_wrappers(fake_bin, os.path.join(tmp, "usr"))
    env = dict(os.environ)
    env["PATH"] = fake_bin + os.pathsep + env.get("PATH", "")
    for var in ("MPI_HOME", "CMAKE_PREFIX_PATH"):
        env.pop(var, None)
    check(shutil.which("mpicxx", path=env["PATH"]) == os.path.join(fake_bin, "mpicxx")
          and shutil.which("mpiexec", path=env["PATH"]) == os.path.join(fake_bin, "mpiexec"),
          "the OpenMPI-style mpicxx and mpiexec come first on PATH")

    # 1. Control: FindMPI on its own falls into the trap.
    plain = os.path.join(tmp, "plain")
    os.makedirs(plain)
    with open(os.path.join(plain, "CMakeLists.txt"), "w") as f:
        f.write("cmake_minimum_required(VERSION 3.22)\nproject(plain LANGUAGES C CXX)\n"
                "find_package(MPI REQUIRED COMPONENTS CXX)\n"
                "file(WRITE ${CMAKE_BINARY_DIR}/main.cpp \"int main() { return 0; }\")\n"
                "add_executable(plain ${CMAKE_BINARY_DIR}/main.cpp)\n"
                "target_link_libraries(plain PRIVATE MPI::MPI_CXX)\n")
    rc, out = configure(plain, os.path.join(tmp, "plain-build"), env)
    print(out[-3000:])
    check(rc != 0 and "includes non-existent path" in out and "openmpi/include" in out,
          "control: a plain find_package(MPI) stops with 'Imported target \"MPI::MPI_CXX\" "
          "includes non-existent path .../openmpi/include'")

    # 2. Tessera's configure finds MPICH anyway.
    build = os.path.join(tmp, "build")
    rc, out = configure(SOURCE, build, env)
    print(out)
    check(rc == 0, "Tessera configures with the OpenMPI-style wrappers first on PATH")
    mpi_lines = [line for line in out.splitlines() if line.startswith("-- MPI: ")]
    check(len(mpi_lines) == 1 and "MPICH" in mpi_lines[0],
          "the configure output names the MPI it found: %s" % (mpi_lines or "(no '-- MPI:' line)"))
    mpiexec = cache_value(build, "TESSERA_MPIEXEC")
    check(mpiexec is not None and not mpiexec.startswith(fake_bin)
          and os.path.basename(mpiexec) in ("mpiexec.mpich", "mpiexec.hydra", "mpiexec"),
          "TESSERA_MPIEXEC is MPICH's launcher, not the mpiexec on PATH: %s" % mpiexec)
    version = subprocess.run([mpiexec, "--version"], capture_output=True, text=True, timeout=30)
    check("HYDRA" in version.stdout, "%s --version says Hydra (MPICH's launcher)" % mpiexec)
    compiler = cache_value(build, "MPI_CXX_COMPILER")
    check(compiler is not None and not compiler.startswith(fake_bin),
          "MPI_CXX_COMPILER is MPICH's wrapper: %s" % compiler)

    # 3. No MPICH: a clear refusal. /usr/bin and /bin are ignored by find_program,
    # so only the OpenMPI-style wrappers remain (compilers and make given by path).
    rc, out = configure(SOURCE, os.path.join(tmp, "build-no-mpich"), env, "-DTESSERA_BUILD_TESTS=OFF",
                        "-DCMAKE_MAKE_PROGRAM=" + (shutil.which("make") or "make"),
                        "-DCMAKE_IGNORE_PATH=/usr/bin;/bin;/usr/local/bin")
    print(out[-3000:])
    out = " ".join(out.split())  # CMake wraps its messages
    check(rc != 0 and "MPICH not found" in out and "apt-get install mpich libmpich-dev" in out,
          "without MPICH the configure stops and names the packages (mpich libmpich-dev)")
    check("TESSERA_PARTS=client" in out, "... and says that a client-only build needs no MPI")
