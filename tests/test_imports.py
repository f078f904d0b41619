"""The package's import graph (module-level and in-function imports alike) has no cycle: interfaces never import
their implementations, and factories live apart from both."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

import kiterunner


def _import_graph(root: Path) -> nx.DiGraph:
    modules = {}
    for path in root.rglob("*.py"):
        parts = path.relative_to(root.parent).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph = nx.DiGraph()
    graph.add_nodes_from(modules)
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                targets = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            graph.add_edges_from((name, t) for t in targets if t in modules and t != name)
    return graph


def test_the_import_graph_has_no_cycle():
    graph = _import_graph(Path(kiterunner.__file__).parent)
    assert graph.number_of_edges() > 100  # the walk found the package's imports
    cycle = next(iter(nx.simple_cycles(graph)), None)
    assert cycle is None, " -> ".join([*cycle, cycle[0]])
