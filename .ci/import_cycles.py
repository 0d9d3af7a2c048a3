#!/usr/bin/env python3
"""Fails when the root crate's modules import each other in a cycle.

Nodes are the files of `src/` (the binary aside); an edge a -> b is a `crate::…`,
`super::…` or `self::…` path in a's code (comments, re-exports `pub use …;` and the
inline `tests` module left out) that resolves to a module in file b. Prints every
strongly connected component of more than one file and exits 1 if there is any.
"""
import pathlib
import re
import sys

SRC = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".") / "src"


def module_of(rel):
    parts = list(rel.parts)
    if parts == ["lib.rs"]:
        return ()
    if parts[-1] == "mod.rs":
        return tuple(parts[:-1])
    return tuple(parts[:-1]) + (parts[-1][:-3],)


modules = {
    module_of(p.relative_to(SRC)): p
    for p in SRC.rglob("*.rs")
    if p.relative_to(SRC).parts[0] != "bin"
}


def code_of(path):
    text = path.read_text()
    cut = text.find("#[cfg(test)]\nmod tests")
    if cut >= 0:
        text = text[:cut]
    text = re.sub(r"//[^\n]*", "", text)
    return re.sub(r"\bpub(\([^)]*\))?\s+use\s[^;]*;", "", text)


def resolve(path):
    for k in range(len(path), -1, -1):
        if tuple(path[:k]) in modules:
            return tuple(path[:k])
    return None


def group_items(text, start):
    depth, j = 1, start
    while depth and j < len(text):
        depth += {"{": 1, "}": -1}.get(text[j], 0)
        j += 1
    items = []
    for item in text[start : j - 1].split(","):
        item = re.sub(r"::\{.*", "", item.strip().split(" as ")[0])
        items.append([s for s in item.split("::") if s and s != "self"])
    return items


edges = {}
for module, path in modules.items():
    code = code_of(path)
    targets = set()
    for m in re.finditer(r"\b(crate|super|self)((?:::\w+)*)(::\{)?", code):
        base = {"crate": [], "super": list(module[:-1]), "self": list(module)}[m.group(1)]
        prefix = base + [s for s in m.group(2).split("::") if s]
        for rest in group_items(code, m.end()) if m.group(3) else [[]]:
            target = resolve(prefix + rest)
            if target is not None and target != module:
                targets.add(target)
    edges[module] = targets

# Tarjan's strongly connected components
index, low, stack, on_stack, cycles = {}, {}, [], set(), []
sys.setrecursionlimit(10_000)


def visit(v):
    index[v] = low[v] = len(index)
    stack.append(v)
    on_stack.add(v)
    for w in edges[v]:
        if w not in index:
            visit(w)
            low[v] = min(low[v], low[w])
        elif w in on_stack:
            low[v] = min(low[v], index[w])
    if low[v] == index[v]:
        component = []
        while True:
            w = stack.pop()
            on_stack.discard(w)
            component.append(w)
            if w == v:
                break
        if len(component) > 1:
            cycles.append(sorted("/".join(c) or "lib" for c in component))


for v in modules:
    if v not in index:
        visit(v)
for c in cycles:
    print("import cycle:", " <-> ".join(c))
sys.exit(1 if cycles else 0)
