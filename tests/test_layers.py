"""The package's import graph: layered (import-linter, in `make test`) and without cycles."""

from __future__ import annotations

import grimp


def _cycles(graph) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    modules = sorted(graph.modules)
    edges = {m: sorted(graph.find_modules_directly_imported_by(m)) for m in modules}
    index, low, on, stack, found, counter = {}, {}, set(), [], [], [0]
    for root in modules:
        if root in index:
            continue
        work = [(root, iter(edges[root]))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(edges[w])))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_the_import_graph_has_no_cycle_even_through_function_local_imports():
    graph = grimp.build_graph("rollerblader_ocp")  # local imports are edges too
    assert len(graph.modules) > 90
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_cycle():
    graph = grimp.ImportGraph()
    for m in ("p", "p.a", "p.b", "p.c"):
        graph.add_module(m)
    graph.add_import(importer="p.a", imported="p.b")
    graph.add_import(importer="p.b", imported="p.c")
    assert _cycles(graph) == []
    graph.add_import(importer="p.c", imported="p.a")
    assert _cycles(graph) == [["p.a", "p.b", "p.c"]]


def test_no_general_layer_imports_the_paper_package_beyond_the_listed_exceptions():
    graph = grimp.build_graph("rollerblader_ocp")
    paper = {m for m in graph.modules if m.startswith("rollerblader_ocp.paper")}
    general = {m for m in graph.modules
               if m.startswith("rollerblader_ocp.") and m not in paper}
    direct = sorted((a, b) for a in general for b in graph.find_modules_directly_imported_by(a)
                    if b in paper)
    # the remaining work of "one robot identity" (docs/architecture.md); it may only shrink
    assert len(direct) <= 10, direct
