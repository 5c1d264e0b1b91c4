#!/usr/bin/env python3
"""Fails when an area includes an area above it (issue #20).

The layer order is the line after "Layer order" in docs/ARCHITECTURE.md, e.g.
    core -> io | geometry | nn -> ...
Areas joined by '|' share a layer and must not include each other; an area may include only the
layers below it. Every `#include "spa/AREA/..."` line under include/spa/ and src/ is checked
(src/plugins counts as the area 'plugins'). bench/ may use the CLI only through spa/cli/cli_util.h
(no cycle between spa_cli and spa_bench). Usage: layers_check.py [REPO_ROOT]
"""
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
doc = open(os.path.join(root, "docs", "ARCHITECTURE.md"), encoding="utf-8").read().splitlines()
order = None
for i, line in enumerate(doc):
    if "Layer order" in line:
        order = next(l for l in doc[i + 1:] if "->" in l)
        break
if order is None:
    sys.exit("layers_check: docs/ARCHITECTURE.md has no 'Layer order' line")
rank = {}
for r, group in enumerate(order.strip().strip("`").split("->")):
    for area in group.split("|"):
        rank[area.strip()] = r

include_re = re.compile(r'^\s*#\s*include\s+"spa/([a-z0-9_]+)/([^"]+)"')
errors = []
checked = 0
for top in ("include/spa", "src"):
    base = os.path.join(root, top)
    for dirpath, _, files in os.walk(base):
        rel = os.path.relpath(dirpath, base)
        if rel == ".":
            continue
        area = rel.split(os.sep)[0]
        for f in sorted(files):
            path = os.path.join(dirpath, f)
            if area not in rank:
                errors.append(f"{top}/{rel}/{f}: area '{area}' is not in the layer order of docs/ARCHITECTURE.md")
                break
            for n, line in enumerate(open(path, encoding="utf-8", errors="replace"), 1):
                m = include_re.match(line)
                if not m:
                    continue
                checked += 1
                dep = m.group(1)
                if dep == area:
                    continue
                if dep not in rank:
                    errors.append(f"{top}/{rel}/{f}:{n}: includes unknown area '{dep}'")
                elif rank[dep] >= rank[area]:
                    errors.append(f"{top}/{rel}/{f}:{n}: '{area}' includes spa/{dep}/{m.group(2)}, "
                                  f"which is {'beside' if rank[dep] == rank[area] else 'above'} it")
bench = os.path.join(root, "bench")
for f in sorted(os.listdir(bench)):
    for n, line in enumerate(open(os.path.join(bench, f), encoding="utf-8", errors="replace"), 1):
        m = include_re.match(line)
        if m and m.group(1) == "cli" and m.group(2) != "cli_util.h":
            errors.append(f"bench/{f}:{n}: bench includes spa/cli/{m.group(2)} (only cli_util.h: no cycle with spa_cli)")
if errors:
    print("\n".join(errors))
    sys.exit(1)
print(f"layers_check: {checked} includes follow the layer order ({order.strip()})")
