#!/usr/bin/env python3
"""Include cycles between modules of the source tree, and includes that cross a layer.

A module is one header with its source: include/wla3/LIB/x.h and src/x.cc of one library
folder, or a private src/x.h with src/x.cc. A pimpl pair x and x_impl is one module. An
edge runs from a module to every module whose header one of its files includes. Any
strongly connected set of two or more modules is a cycle: a change to one of them is a
change to all, and none of them can be tested or understood alone.

Besides, no stage (core/stages) includes a DDS header (wla3/dds/...): stages get their
transport from the worker, through the stage context.

  include_cycles.py [ROOT]   exit 0 when there is neither; else each cycle, with one
                             include that closes it, and each layer breach, exit 1
"""
import os
import re
import sys

SOURCE_TREES = ("core", "coordinator", "worker", "services", "clients")
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.M)


def library_root(path):
    """The library folder of a file: the nearest folder above it with an include/ or src/."""
    d = os.path.dirname(path)
    while d and d != ".":
        base = os.path.basename(d)
        if base in ("include", "src"):
            return os.path.dirname(d)
        d = os.path.dirname(d)
    return os.path.dirname(path)


def module_of(path):
    root = library_root(path)
    rel = os.path.relpath(path, root)
    parts = rel.split(os.sep)
    if parts[0] == "include":
        parts = parts[3:] if len(parts) > 3 and parts[1] == "wla3" else parts[1:]
    elif parts[0] == "src":
        parts = parts[1:]
    stem = os.path.splitext("/".join(parts))[0]
    if stem.endswith("_impl"):
        stem = stem[: -len("_impl")]
    return root + ":" + stem


def collect(root):
    files = []
    for tree in SOURCE_TREES:
        for d, _, names in os.walk(os.path.join(root, tree)):
            for n in names:
                if n.endswith((".h", ".cc")):
                    files.append(os.path.relpath(os.path.join(d, n), root))
    return sorted(files)


def include_dirs(files):
    dirs = set()
    for f in files:
        parts = f.split(os.sep)
        if "include" in parts:
            dirs.add(os.sep.join(parts[: parts.index("include") + 1]))
    return sorted(dirs)


def resolve(root, including, name, dirs, known):
    local = os.path.normpath(os.path.join(os.path.dirname(including), name))
    if local in known:
        return local
    for d in dirs:
        p = os.path.normpath(os.path.join(d, name))
        if p in known:
            return p
    return None  # a system, third-party or generated header


def strongly_connected(graph):
    """Tarjan's algorithm, iterative: the components, each a sorted list."""
    index, low, on_stack, stack, out = {}, {}, set(), [], []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, it = work[-1]
            advanced = False
            for nxt in it:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph.get(nxt, ())))))
                    advanced = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    m = stack.pop()
                    on_stack.discard(m)
                    comp.append(m)
                    if m == node:
                        break
                out.append(sorted(comp))
    return out


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")
    root = os.path.abspath(root)
    os.chdir(root)
    files = collect(".")
    known = set(files)
    dirs = include_dirs(files)
    graph, witness, breaches = {}, {}, []
    for f in files:
        src = module_of(f)
        graph.setdefault(src, set())
        with open(f, encoding="utf-8", errors="replace") as fh:
            text = fh.read()
        for name in INCLUDE.findall(text):
            if f.startswith("core/stages/") and name.startswith("wla3/dds/"):
                breaches.append(f"{f} includes {name}: a stage takes its transport from the "
                                "stage context, not from DDS")
            target = resolve(".", f, name, dirs, known)
            if target is None:
                continue
            dst = module_of(target)
            if dst != src:
                graph[src].add(dst)
                witness.setdefault((src, dst), f"{f} includes \"{name}\"")
    cycles = [c for c in strongly_connected(graph) if len(c) > 1]
    for c in cycles:
        members = set(c)
        print(f"include cycle among {len(c)} modules: {', '.join(c)}")
        for m in c:
            for n in sorted(graph[m] & members):
                print(f"  {witness[(m, n)]}")
    for b in breaches:
        print(b)
    print(f"modules={len(graph)} edges={sum(len(v) for v in graph.values())} "
          f"cycles={len(cycles)} layer_breaches={len(breaches)}")
    return 1 if cycles or breaches else 0


if __name__ == "__main__":
    sys.exit(main())
