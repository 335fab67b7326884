#!/usr/bin/env python3
"""The documentation stays true to the tree: every relative link in
README.md, CONTRIBUTING.md and docs/*.md resolves (the file exists; an
anchor names a heading of the target, by GitHub's heading slugs), and every
option that a program's --help lists appears in docs/configuration.md.

Environment: TESSERA_SOURCE_DIR (the checkout), TESSERA_BUILD_DIR (its
build, for the programs' --help)."""

import glob
import os
import re
import subprocess
import sys

SOURCE = os.environ["TESSERA_SOURCE_DIR"]
BIN = os.path.join(os.environ["TESSERA_BUILD_DIR"], "bin")


def slugs(path):
    """GitHub's anchors of the headings of a Markdown file: lower case,
    punctuation but - and _ dropped, spaces to -, repeats numbered."""
    out, seen, in_code = set(), {}, False
    for line in open(path, encoding="utf-8"):
        if line.startswith("```"):
            in_code = not in_code
            continue
        m = None if in_code else re.match(r"^(#{1,6})\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", m.group(2)).strip().lower()
        s = re.sub(r"[^\w\- ]", "", text).replace(" ", "-")
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else "%s-%d" % (s, n))
    return out


def broken_links():
    files = ["README.md", "CONTRIBUTING.md"] + sorted(
        os.path.relpath(p, SOURCE) for p in glob.glob(os.path.join(SOURCE, "docs", "*.md")))
    link = re.compile(r"(?<!\!)\[[^\]]*\]\(([^)\s]+)\)")
    broken, checked = [], 0
    for f in files:
        text = re.sub(r"```.*?```", "", open(os.path.join(SOURCE, f), encoding="utf-8").read(), flags=re.S)
        for target in link.findall(text):
            if re.match(r"^[a-z]+:", target):
                continue  # http:, mailto:
            checked += 1
            path, _, anchor = target.partition("#")
            dest = os.path.normpath(os.path.join(SOURCE, os.path.dirname(f), path)) if path else os.path.join(SOURCE, f)
            if not os.path.exists(dest):
                broken.append("%s: %s (no such file)" % (f, target))
            elif anchor and (os.path.isdir(dest) or anchor not in slugs(dest)):
                broken.append("%s: %s (no heading #%s)" % (f, target, anchor))
    return checked, len(files), broken


def undocumented_options():
    doc = open(os.path.join(SOURCE, "docs", "configuration.md"), encoding="utf-8").read()
    programs = [("tessera-server", [os.path.join(BIN, "tessera-server"), "--help"]),
                ("tessera-client", [os.path.join(BIN, "tessera-client"), "--help"]),
                ("tessera-render", [os.path.join(BIN, "tessera-render"), "--help"]),
                ("tessera-build", [os.path.join(BIN, "tessera-build"), "--help"]),
                ("tessera-build add", [os.path.join(BIN, "tessera-build"), "add", "--help"]),
                ("run_wall.sh", [os.path.join(SOURCE, "scripts", "run_wall.sh"), "--help"])]
    missing, checked = [], 0
    for name, cmd in programs:
        help_text = subprocess.run(cmd, capture_output=True, text=True, timeout=60).stdout
        options = sorted(set(re.findall(r"(?:^|[ ,])(--[a-z][a-z0-9-]*)", help_text, flags=re.M)) - {"--help"})
        if not options:
            missing.append("%s: --help listed no option (did it run?)" % name)
        for o in options:
            checked += 1
            if not re.search(r"(^|[^a-z-])%s([^a-z-]|$)" % re.escape(o), doc, flags=re.M):
                missing.append("%s %s" % (name, o))
    return checked, missing


def main():
    checked, files, broken = broken_links()
    for b in broken:
        print("BROKEN " + b)
    print("%d relative links in %d files, %d broken" % (checked, files, len(broken)))
    options, missing = undocumented_options()
    for m in missing:
        print("NOT IN docs/configuration.md: " + m)
    print("%d options of the programs' --help, %d not in docs/configuration.md" % (options, len(missing)))
    sys.exit(1 if broken or missing else 0)


if __name__ == "__main__":
    main()
