#!/usr/bin/env python3
"""Checks the include graph of core/ (run by ctest as core_includes_form_layers_without_cycles).

Reads every #include "..." of core/include and core/src, resolved as the compiler does (the
including file's folder, then core/include), and fails when
  - the files include each other in a cycle, or
  - a folder includes one above it in LAYERS (bottom first), except the vocabulary headers
    in SHARED, which include nothing of core and which every layer may use.
Prints the folder-level graph either way: `scripts/check-includes.py [REPO]`.
"""
import collections
import os
import re
import sys

# bottom first: a folder may include its own files and those of the folders before it
LAYERS = ["contact", "engine", "spec", "scene", "analysis", "measure", "run", "io", "tools"]
# value types and the observer interface: leaves that any layer may include
SHARED = {"engine/vec3.hpp", "run/run_events.hpp"}

root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
core = os.path.normpath(os.path.join(root, "core"))
include = os.path.join(core, "include")


def folder(path):
    """The layer of a file: core/include/chute/<layer>/x.hpp, core/src/<layer>/x.cpp, core/<layer>/x.cpp."""
    parts = os.path.relpath(path, core).split(os.sep)
    parts = parts[2:] if parts[0] == "include" else parts[1:] if parts[0] == "src" else parts
    return parts[0] if len(parts) > 1 else "(top)"


def shared_name(path):
    return os.path.relpath(path, os.path.join(include, "chute")).replace(os.sep, "/")


files = [os.path.join(d, f) for d, _, fs in os.walk(core) for f in fs if f.endswith((".hpp", ".cpp", ".h"))]
edges = collections.defaultdict(set)
problems = []
for f in files:
    with open(f, encoding="utf-8", errors="replace") as text:
        for line in text:
            m = re.match(r'\s*#\s*include\s*"([^"]+)"', line)
            if not m:
                continue
            where = [os.path.join(os.path.dirname(f), m.group(1)), os.path.join(include, m.group(1))]
            target = next((os.path.normpath(w) for w in where if os.path.exists(w)), None)
            if target is None:
                problems.append(f"{os.path.relpath(f, root)}: cannot resolve \"{m.group(1)}\"")
            else:
                edges[os.path.normpath(f)].add(target)

# cycles among files
state, stack = {}, []


def visit(u):
    state[u] = "open"
    stack.append(u)
    for v in sorted(edges.get(u, ())):
        if state.get(v) == "open":
            cycle = stack[stack.index(v):] + [v]
            problems.append("include cycle: " + " -> ".join(os.path.relpath(x, core) for x in cycle))
        elif v not in state:
            visit(v)
    stack.pop()
    state[u] = "done"


for f in sorted(edges):
    if f not in state:
        visit(f)

# arrows up the layers
graph = collections.defaultdict(set)
for u, vs in edges.items():
    for v in vs:
        a, b = folder(u), folder(v)
        if a == b:
            continue
        graph[a].add(b)
        if a not in LAYERS or b not in LAYERS:
            problems.append(f"{os.path.relpath(u, core)}: folder {a if a not in LAYERS else b} is not in LAYERS")
        elif LAYERS.index(b) > LAYERS.index(a) and shared_name(v) not in SHARED:
            problems.append(f"{os.path.relpath(u, core)} ({a}) includes {os.path.relpath(v, core)} ({b}, a layer above)")
for s in SHARED:
    path = os.path.join(include, "chute", s)
    inside = [os.path.relpath(t, core) for t in edges.get(os.path.normpath(path), ())]
    if inside:
        problems.append(f"{s} is shared by every layer but includes {', '.join(inside)}")

print("folder -> the folders it includes (bottom first):")
for a in sorted(graph, key=lambda x: LAYERS.index(x) if x in LAYERS else -1):
    print(f"  {a:9s} -> {', '.join(sorted(graph[a], key=lambda x: LAYERS.index(x) if x in LAYERS else -1))}")
print(f"{len(files)} files, {sum(len(v) for v in edges.values())} includes within core/")
for p in problems:
    print("FAIL:", p)
sys.exit(1 if problems else 0)
