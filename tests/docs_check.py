#!/usr/bin/env python3
"""Fails when tracked text dates a figure by the work sitting that produced it, or carries an
absolute path of one machine (ctest Docs.*; registered in tests/docs/CMakeLists.txt).

A figure is dated by its commit and date (docs/BENCHMARKS.md), never by a sitting number; a
command is written with paths relative to the folder it runs in. Checked: every text file that
`git ls-files` lists under REPO_ROOT (without git, or outside a work tree: every file under it,
except build folders, node_modules and .git). Binary files (a NUL byte in the first 8 KiB) are
skipped.

  SITTING  the word "session" or "sessions", a space, then a digit (any case)
  PATH     a home, root or work folder at the start of an absolute path (slash, name, slash), or
           the scratch folders of one machine under the system temp folder (a, n / s, t, a, g, e)

Allowed (ALLOW below, each a file and a regular expression its offending line must match): the
hostile-request test asks spa view for a root-owned file through a doubled slash on purpose (an
attack string, not a machine path). Nothing else is allowed; this script's own patterns are
written so that they do not match themselves.

Usage: docs_check.py [--check sittings|paths|all] [REPO_ROOT]
"""
import os
import re
import subprocess
import sys

SITTING = re.compile(r"\bsessions?[ ]\d", re.IGNORECASE)
PATH = re.compile(r"/(?:wor[k]|roo[t]|hom[e])/|/tmp/a[n](?![a-z])|/tmp/stag[e]/")
ALLOW = [
    ("tests/cli/test_hostile_requests.cpp", re.compile(r'get\("//roo[t]/\.bashrc"\)')),
]
SKIP_DIRS = {".git", "node_modules", "__pycache__"}


def tracked_files(root):
    try:
        out = subprocess.run(["git", "-C", root, "ls-files", "-z"], capture_output=True, check=True)
        files = [f for f in out.stdout.decode("utf-8", "replace").split("\0") if f]
        if files:
            return files
    except (OSError, subprocess.CalledProcessError):
        pass
    files = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in SKIP_DIRS and not d.startswith("build")]
        for name in filenames:
            files.append(os.path.relpath(os.path.join(dirpath, name), root))
    return files


def text_of(path):
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return None  # listed by git but deleted in the work tree
    if b"\0" in data[:8192]:
        return None
    return data.decode("utf-8", "replace")


def main(argv):
    check = "all"
    args = list(argv)
    if args[:1] == ["--check"]:
        check = args[1]
        args = args[2:]
    if check not in ("sittings", "paths", "all"):
        sys.exit("docs_check: --check takes sittings, paths or all, not '%s'" % check)
    root = os.path.abspath(args[0] if args else os.path.join(os.path.dirname(__file__), ".."))
    patterns = []
    if check in ("sittings", "all"):
        patterns.append(("dates a figure by a sitting; give the commit and date instead", SITTING))
    if check in ("paths", "all"):
        patterns.append(("an absolute path of one machine; write it relative to the folder it runs in", PATH))
    errors = []
    for rel in sorted(tracked_files(root)):
        text = text_of(os.path.join(root, rel))
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            for why, pattern in patterns:
                if not pattern.search(line):
                    continue
                if any(rel == f and allowed.search(line) for f, allowed in ALLOW):
                    continue
                errors.append("%s:%d: %s: %s" % (rel, number, why, line.strip()[:160]))
    for e in errors:
        print(e)
    if errors:
        print("docs_check: %d line(s) to fix (%s)" % (len(errors), check))
        return 1
    print("docs_check: ok (%s)" % check)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
