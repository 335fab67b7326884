#!/usr/bin/env python3
"""The include rule of docs/architecture.md: a file includes only headers of
its own target and of the targets that target links (PUBLIC dependencies of
those pass on, PRIVATE ones do not, as CMake's usage requirements go), and
the headers of a few external libraries only where its target links them.

Reads the CMakeLists.txt files (add_library, add_executable,
target_link_libraries, set and list(APPEND) of source and library lists) and
the #include lines of every C++ file git tracks. A header belongs to the
library of its folder; a source file to the targets that list it. Prints one
line per broken rule (file:line: what and why) and exits 1 when there is one.

Usage: scripts/check_includes.py [--root DIR] [--list]
  --list  print each target, its sources and what it may include, then check
"""
import argparse
import collections
import functools
import os
import re
import subprocess
import sys

# External headers that need a target linked to be included.
EXTERNAL = [
    (re.compile(r"mpi\.h$"), "MPI::MPI_CXX"),
    (re.compile(r"EGL/"), "OpenGL::EGL"),
    (re.compile(r"GL/|GLES"), "OpenGL::OpenGL"),
    (re.compile(r"GLFW/"), "glfw"),
    (re.compile(r"(boost/|asio)"), "Boost::system"),
    (re.compile(r"OpenImageIO/"), "OpenImageIO::OpenImageIO"),
    (re.compile(r"meshoptimizer\.h$"), "meshoptimizer::meshoptimizer"),
    (re.compile(r"zstd\.h$"), "zstd::libzstd_shared"),
    (re.compile(r"xxhash\.h$"), "PkgConfig::XXHASH"),
    (re.compile(r"CLI/"), "CLI11::CLI11"),
    (re.compile(r"embree3/"), "embree"),
    (re.compile(r"openssl/"), "OpenSSL::Crypto"),
    (re.compile(r"^hdf5\.h$"), "HDF5::HDF5"),
    (re.compile(r"gtest/|gmock/"), "GTest::gtest"),
]
# Targets that stand for one another (a test links gtest_main, which brings gtest).
ALIASES = {"GTest::gtest_main": ["GTest::gtest"], "OpenGL::GL": ["OpenGL::OpenGL"]}
SCOPES = ("PUBLIC", "PRIVATE", "INTERFACE")


def cmake_commands(text):
    """(name, [arguments]) of each command in a CMakeLists.txt, comments dropped."""
    text = re.sub(r"#[^\n]*", "", text)
    for m in re.finditer(r"\b([A-Za-z_]+)\s*\(([^()]*(?:\([^()]*\)[^()]*)*)\)", text):
        yield m.group(1).lower(), re.findall(r'"[^"]*"|[^\s]+', m.group(2))


class Layout:
    def __init__(self, root):
        self.root = root
        self.sources = collections.defaultdict(set)   # target -> files (repo paths)
        self.deps = collections.defaultdict(list)     # target -> [(scope, dependency)]
        self.folder_libraries = collections.defaultdict(list)  # folder -> libraries defined there
        self.file_targets = collections.defaultdict(set)
        for dirpath, dirnames, filenames in os.walk(root):
            dirnames[:] = [d for d in dirnames if not (d.startswith(".") or re.fullmatch(r"build(-.*)?|out", d))]
            if "CMakeLists.txt" in filenames:
                self._read(os.path.join(dirpath, "CMakeLists.txt"))
        for target, files in self.sources.items():
            for f in files:
                self.file_targets[f].add(target)

    def _read(self, path):
        folder = os.path.relpath(os.path.dirname(path), self.root)
        folder = "" if folder == "." else folder
        variables = {"CMAKE_CURRENT_SOURCE_DIR": os.path.join(self.root, folder), "PROJECT_SOURCE_DIR": self.root}

        def expand(args):
            out = []
            for a in args:
                a = a.strip('"')
                m = re.fullmatch(r"\$\{(\w+)\}", a)
                if m and isinstance(variables.get(m.group(1)), list):
                    out.extend(variables[m.group(1)])
                    continue
                a = re.sub(r"\$\{(\w+)\}", lambda v: str(variables.get(v.group(1), v.group(0))), a)
                out.append(a)
            return out

        def source_file(a):
            if not re.search(r"\.(c|cc|cpp|h|hpp)$", a):
                return None
            full = a if os.path.isabs(a) else os.path.join(self.root, folder, a)
            return os.path.relpath(os.path.normpath(full), self.root)

        with open(path, encoding="utf-8") as f:
            text = f.read()
        commands = list(cmake_commands(text))
        i = 0
        while i < len(commands):
            name, args = commands[i]
            i += 1
            if name == "foreach":
                # foreach(v IN LISTS list) or foreach(v a b c): the body once per value.
                end = i
                while commands[end][0] != "endforeach":
                    end += 1
                body, values = commands[i:end], expand(args[1:])
                if values[:2] == ["IN", "LISTS"]:
                    values = [x for v in args[3:] for x in variables.get(v, [])]
                unrolled = [(n, [a.replace("${%s}" % args[0], v) for a in body_args]) for v in values
                            for n, body_args in body]
                commands[i:end + 1] = unrolled
                continue
            args = expand(args)
            if name == "set" and args:
                # Every value a variable takes in any branch (if/else pick
                # platform files): a file any configuration compiles counts.
                before = variables.get(args[0])
                variables[args[0]] = (before if isinstance(before, list) else []) + args[1:]
            elif name == "list" and len(args) > 2 and args[0] == "APPEND":
                variables.setdefault(args[1], [])
                if isinstance(variables[args[1]], list):
                    variables[args[1]] = variables[args[1]] + args[2:]
            elif name in ("add_library", "add_executable") and args:
                target = args[0]
                if name == "add_library" and "INTERFACE" not in args[1:2] and not folder.startswith(("tests", "bench")):
                    self.folder_libraries[folder].append(target)
                for a in args[1:]:
                    s = source_file(a)
                    if s:
                        self.sources[target].add(s)
                self.sources.setdefault(target, set())
            elif name == "target_link_libraries" and args:
                scope = "PUBLIC"  # the plain signature passes everything on
                for a in args[1:]:
                    if a in SCOPES:
                        scope = a
                    else:
                        self.deps[args[0]].append((scope, a))

    @functools.lru_cache(maxsize=None)
    def visible(self, target):
        """What a file of `target` may include: itself, what it links, and what
        those pass on (their PUBLIC and INTERFACE dependencies, recursively)."""
        seen = {target}
        todo = [d for _, d in self.deps.get(target, [])]
        while todo:
            t = todo.pop()
            if t in seen:
                continue
            seen.add(t)
            todo.extend(ALIASES.get(t, []))
            todo.extend(d for scope, d in self.deps.get(t, []) if scope != "PRIVATE")
        return frozenset(seen)

    def owners(self, path, includers):
        """The targets a file is compiled for: those that list it, else (a
        header) the library of its folder, else (a helper header of tests or
        benchmarks) the targets of the files that include it. None: a source
        file that no target compiles."""
        if path in self.file_targets:
            return self.file_targets[path]
        if not path.endswith((".h", ".hpp")):
            return set()  # a source file no target compiles
        folder = os.path.dirname(path)
        if self.folder_libraries.get(folder):
            return set(self.folder_libraries[folder])
        owners, seen, todo = set(), {path}, list(includers.get(path, ()))
        while todo:
            f = todo.pop()
            if f in seen:
                continue
            seen.add(f)
            if f in self.file_targets or self.folder_libraries.get(os.path.dirname(f)):
                owners |= self.owners(f, includers)
            else:
                todo.extend(includers.get(f, ()))
        return owners

    def header_library(self, path):
        """The library a project header belongs to (None: a test or benchmark helper)."""
        libraries = self.folder_libraries.get(os.path.dirname(path))
        return libraries[0] if libraries else None


def tracked_files(root):
    """The C and C++ files git tracks, scripts/ aside (helpers built by scripts, not CMake)."""
    out = subprocess.run(["git", "-C", root, "ls-files"], capture_output=True, text=True, check=True).stdout
    return [f for f in out.split() if re.search(r"\.(c|cc|cpp|h|hpp)$", f) and not f.startswith("scripts/")]


def includes(root, path):
    """(line number, '<' or '"', name, project header or None) of each #include of a file."""
    with open(os.path.join(root, path), encoding="utf-8", errors="replace") as f:
        lines = f.readlines()
    for number, line in enumerate(lines, 1):
        m = re.match(r'\s*#\s*include\s*([<"])([^">]+)[">]', line)
        if not m:
            continue
        header = None
        if m.group(1) == '"':
            local = os.path.normpath(os.path.join(os.path.dirname(path), m.group(2)))
            for candidate in (local, m.group(2)):
                if os.path.exists(os.path.join(root, candidate)):
                    header = candidate
                    break
        yield number, m.group(1), m.group(2), header


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    parser.add_argument("--list", action="store_true")
    args = parser.parse_args()
    root = os.path.abspath(args.root)
    layout = Layout(root)
    files = tracked_files(root)
    if args.list:
        for t in sorted(layout.sources):
            print(f"{t}: {len(layout.sources[t])} sources; may include {sorted(layout.visible(t) - {t})}")
    file_includes = {path: list(includes(root, path)) for path in files}
    includers = collections.defaultdict(set)
    for path in files:
        for _, _, _, header in file_includes[path]:
            if header:
                includers[header].add(path)
    problems = []
    unowned = []
    for path in files:
        owners = layout.owners(path, includers)
        if not owners:
            unowned.append(path)
            continue
        for number, kind, name, header in file_includes[path]:
            if kind == '"':
                if header is None:
                    continue  # a generated or system header in quotes
                library = layout.header_library(header)
                if library is None:
                    # A helper of tests or benchmarks: only tests and benchmarks include it.
                    if not path.startswith(("tests/", "bench/")):
                        problems.append(f"{path}:{number}: includes {header}, a test helper, outside tests/ and bench/")
                    continue
                needed, what = library, f"{header} of {library}"
            else:
                needed = next((target for pattern, target in EXTERNAL if pattern.search(name)), None)
                if needed is None:
                    continue
                what = f"<{name}> of {needed}"
            missing = sorted(t for t in owners if needed not in layout.visible(t))
            if missing:
                problems.append(f"{path}:{number}: includes {what}, which {', '.join(missing)} "
                                f"does not link (docs/architecture.md)")
    for path in unowned:
        problems.append(f"{path}: is compiled by no target of the CMakeLists.txt files")
    for p in problems:
        print(p)
    print(f"check_includes: {len(files)} files, {len(problems)} broken include rule{'s' * (len(problems) != 1)}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
