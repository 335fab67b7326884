#!/usr/bin/env python3
"""Reads CTest's JUnit report and prints, one per line, the failed tests whose
only fault is LeakSanitizer's own crash at exit ("LeakSanitizer has
encountered a fatal error" after its stop-the-world tracer caught a signal:
the leak check never ran, so there is no finding either way). Exits 1 when
some failed test shows anything else, so that it is never run again.
Usage: tracer_crashes.py JUNIT_XML"""
import sys
import xml.etree.ElementTree as ET

SIGNATURE = "LeakSanitizer has encountered a fatal error"
REPORTS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer: detected", "runtime error:")


def main():
    crashed, other = [], []
    for case in ET.parse(sys.argv[1]).getroot().iter("testcase"):
        if case.get("status") != "fail":
            continue
        out = case.findtext("system-out") or ""
        if SIGNATURE in out and not any(r in out for r in REPORTS):
            crashed.append(case.get("name"))
        else:
            other.append(case.get("name"))
    for name in crashed:
        print(name)
    return 1 if other else 0


if __name__ == "__main__":
    sys.exit(main())
