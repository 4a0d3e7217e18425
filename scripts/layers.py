#!/usr/bin/env python3
"""Checks the one-way module stacks of docs/architecture.md ("Layers").

Each ```layers CRATE_SRC``` block there lists the crate's top-level modules from the bottom
layer up, one layer a line; a module may import only modules of lower lines. This script reads
every module's non-test source (`crate::x` paths and `use crate::{x, ..}` groups), and fails
on an import of the same or a higher line (a back edge), on a module the block does not list,
and on a cycle between the files of one directory module (`super::x`). It also checks that the
program's subcommands (`sim-harness/src/commands`) import no sibling but the shared ones.

Usage: scripts/layers.py [--graph]   (exit 1 on a violation, each named with its file)
"""
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOC = os.path.join(ROOT, "docs", "architecture.md")
SHARED_COMMANDS = {"args", "progress"}


def code_of(path):
    """The file's text without comments and without its trailing `#[cfg(test)] mod`."""
    text = open(path, encoding="utf-8").read()
    m = re.search(r"#\[cfg\(test\)\]\s*(pub(\(crate\))?\s+)?mod\s+\w+\s*\{", text)
    if m:
        text = text[: m.start()]
    return re.sub(r"//[^\n]*", "", text)


def is_test_file(name):
    return name.endswith(".rs") and "tests" in name


def imports(text, prefix):
    """Module names reached by `prefix::name` paths and `prefix::{name, ..}` groups."""
    found = set()
    for m in re.finditer(prefix + r"::\{([^}]*)\}", text):
        for part in m.group(1).split(","):
            name = part.strip().split("::")[0]
            if re.fullmatch(r"[a-z_][a-z0-9_]*", name):
                found.add(name)
    for m in re.finditer(prefix + r"::([a-z_][a-z0-9_]*)", text):
        found.add(m.group(1))
    return found


def top_level(src):
    """{module: {imported module: first file importing it}} over a crate's source folder."""
    graph = {}
    for base, _, files in os.walk(src):
        for f in sorted(files):
            if not f.endswith(".rs") or is_test_file(f):
                continue
            path = os.path.join(base, f)
            rel = os.path.relpath(path, src)
            top = rel.split(os.sep)[0].removesuffix(".rs")
            if top in ("lib", "main", "commands"):
                continue
            edges = graph.setdefault(top, {})
            for name in imports(code_of(path), r"\bcrate"):
                if name != top:
                    edges.setdefault(name, rel)
    return graph


def layer_blocks():
    text = open(DOC, encoding="utf-8").read()
    blocks = {}
    for m in re.finditer(r"```layers ([\w/.-]+)\n(.*?)```", text, re.S):
        layers = [line.split() for line in m.group(2).strip().splitlines() if line.strip()]
        blocks[m.group(1)] = layers
    return blocks


def check_stack(src_rel, layers, problems, show):
    src = os.path.join(ROOT, src_rel)
    level = {}
    for i, line in enumerate(layers):
        for name in line:
            level[name] = i
    graph = top_level(src)
    # The crate's own capacity constants and aliases live in lib.rs, above every module.
    for module, edges in sorted(graph.items()):
        if module not in level:
            problems.append(f"{src_rel}/{module}: not listed in the `layers {src_rel}` block of docs/architecture.md")
            continue
        for target, where in sorted(edges.items()):
            if target not in level:
                continue  # an item of lib.rs (a constant or an alias), not a module
            if level[target] >= level[module]:
                problems.append(
                    f"{src_rel}/{where}: `{module}` (line {level[module] + 1}) imports `{target}` "
                    f"(line {level[target] + 1}): a module may import only modules of lower lines"
                )
        if show:
            print(f"{src_rel}: {module} -> {', '.join(sorted(t for t in edges if t in level))}")
    for name in level:
        if name not in graph and not os.path.exists(os.path.join(src, name + ".rs")) and not os.path.isdir(os.path.join(src, name)):
            problems.append(f"docs/architecture.md: `layers {src_rel}` lists `{name}`, which {src_rel} does not hold")


def cycles_in_dirs(src_rel, problems):
    """A cycle among the files of one directory module (mod.rs, the facade, left out)."""
    src = os.path.join(ROOT, src_rel)
    for base, _, files in os.walk(src):
        names = [f[:-3] for f in files if f.endswith(".rs") and f != "mod.rs" and not is_test_file(f)]
        subdirs = [d for d in os.listdir(base) if os.path.isdir(os.path.join(base, d))]
        siblings = set(names) | set(subdirs)
        graph = {}
        for n in names:
            text = code_of(os.path.join(base, n + ".rs"))
            graph[n] = {t for t in imports(text, r"\bsuper") if t in siblings and t != n}
        for d in subdirs:
            graph.setdefault(d, set())
        for cycle in find_cycles(graph):
            rel = os.path.relpath(base, ROOT)
            problems.append(f"{rel}: the files {' -> '.join(cycle)} import each other in a cycle")


def find_cycles(graph):
    """One cycle per strongly connected component of more than one node (iterative Tarjan)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter[0]
        counter[0] += 1
        stack.append(start)
        on.add(start)
        while work:
            node, it = work[-1]
            nxt = next(it, None)
            if nxt is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == node:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp) + [sorted(comp)[0]])
            elif nxt not in index:
                index[nxt] = low[nxt] = counter[0]
                counter[0] += 1
                stack.append(nxt)
                on.add(nxt)
                work.append((nxt, iter(sorted(graph.get(nxt, ())))))
            elif nxt in on:
                low[node] = min(low[node], index[nxt])
    return out


def check_commands(problems):
    base = os.path.join(ROOT, "sim-harness", "src", "commands")
    names = {f[:-3] for f in os.listdir(base) if f.endswith(".rs") and f != "mod.rs"}
    for n in sorted(names - SHARED_COMMANDS):
        for t in sorted(imports(code_of(os.path.join(base, n + ".rs")), r"\bsuper") & names):
            if t not in SHARED_COMMANDS:
                problems.append(
                    f"sim-harness/src/commands/{n}.rs imports the subcommand `{t}`: shared work belongs "
                    f"in the library (sim-harness/src/study), shared flags in args"
                )


def main():
    show = "--graph" in sys.argv[1:]
    blocks = layer_blocks()
    problems = []
    for want in ("core/src", "sim-harness/src"):
        if want not in blocks:
            problems.append(f"docs/architecture.md: no ```layers {want}``` block")
    for src_rel, layers in blocks.items():
        check_stack(src_rel, layers, problems, show)
        cycles_in_dirs(src_rel, problems)
    check_commands(problems)
    for p in problems:
        print(p, file=sys.stderr)
    if problems:
        print(f"layers: {len(problems)} violation(s)", file=sys.stderr)
        return 1
    print(f"layers: {', '.join(blocks)}: every import points down")
    return 0


if __name__ == "__main__":
    sys.exit(main())
