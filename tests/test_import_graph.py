"""The layering of ``rnr`` and ``stages``, checked statically (``ast``, nothing imported): no upward imports,
no import cycles between modules of ``rnr/``, no function-level imports of ``rnr`` modules, every ``rnr``
import resolves to a module file, and every package is placed in :data:`LAYERS`."""

from __future__ import annotations

import pytest

from tests.import_closure import Import, ModuleIndex, project_index

LAYERS: tuple[tuple[str, ...], ...] = (
    ("stages",),
    ("rnr.navigation", "rnr.evaluation", "rnr.reporting", "rnr.bench"),
    ("rnr.localization", "rnr.baselines", "rnr.training"),
    ("rnr.mapping", "rnr.rendering", "rnr.data", "rnr.model", "rnr.inference"),
    ("rnr.config", "rnr.io", "rnr.geometry", "rnr.errors", "rnr.device", "rnr.determinism", "rnr"),
)
"""The package layers, top (0) to bottom (4).  A module may import modules of its own layer or of a layer
below (a larger number), never of a layer above; within a layer, imports across packages are fine (but no
module-level cycle, see :func:`test_no_import_cycles`).

* 0 ``stages``: the thin DVC stage scripts (``stages/<name>.py``);
* 1 the applications: ``rnr.navigation``, ``rnr.evaluation``, ``rnr.reporting``, ``rnr.bench``;
* 2 the methods built on maps: ``rnr.localization``, ``rnr.baselines``, ``rnr.training``;
* 3 maps, rendering, data and the model: ``rnr.mapping``, ``rnr.rendering``, ``rnr.data``, ``rnr.model``
  (``rnr/model.py``), ``rnr.inference``;
* 4 the foundations: ``rnr.config``, ``rnr.io``, ``rnr.geometry``, ``rnr.errors``, ``rnr.device``,
  ``rnr.determinism`` and ``rnr`` itself (``rnr/__init__.py`` only).

An entry is a top-level package or module of ``rnr`` (``rnr.<name>``: every module below it shares its
layer) or ``stages`` (all of ``stages/``).  A new package or module of ``rnr`` must be added here."""

LAYER_OF: dict[str, int] = {unit: layer for layer, units in enumerate(LAYERS) for unit in units}
"""Entry of :data:`LAYERS` -> its layer number."""

INDEX = project_index()
TABLE = "LAYERS in tests/test_import_graph.py"


def unit_of(module: str) -> str:
    """The :data:`LAYERS` entry a module belongs to: ``stages``, ``rnr`` (the top ``__init__`` only) or
    ``rnr.<name>`` (whether or not that entry is in the table)."""
    parts = module.split(".")
    if parts[0] == "stages":
        return "stages"
    return ".".join(parts[:2])


def layer_of(module: str) -> int | None:
    return LAYER_OF.get(unit_of(module))


def describe(imp: Import) -> str:
    return f"{imp.where}: `{imp.statement}` imports {imp.target}"


def fail_if(problems: list[str], heading: str) -> None:
    """Fail with ``heading`` and one problem a line (no traceback: the message is the report)."""
    if problems:
        pytest.fail(f"{heading} ({len(problems)}):\n" + "\n".join(problems), pytrace=False)


def unplaced_packages(index: ModuleIndex) -> list[str]:
    unknown: dict[str, list[str]] = {}
    for name, rel in index.files.items():
        if layer_of(name) is None:
            unknown.setdefault(unit_of(name), []).append(str(rel))
    return [f"  {unit} ({', '.join(files)})" for unit, files in sorted(unknown.items())]


def unresolved_imports(index: ModuleIndex) -> list[str]:
    return ["  " + describe(imp) + (" (in `if TYPE_CHECKING:`)" if imp.type_only else "")
            for imp in index.all_imports if not index.exists(imp.target)]


def upward_imports(index: ModuleIndex) -> list[str]:
    """Imports of a higher layer (``TYPE_CHECKING`` ones included: a type-only dependency still points up)."""
    upward, unknown = [], []
    for imp in index.all_imports:
        importer = index.name_of(imp.source)
        src, dst = layer_of(importer), layer_of(imp.target)
        if dst is None and index.exists(imp.target):
            unknown.append(f"  {describe(imp)}: package {unit_of(imp.target)} is not in {TABLE}, add it")
        elif src is not None and dst is not None and dst < src:
            upward.append(f"  {describe(imp)}: {unit_of(importer)} (layer {src}) must not import "
                          f"{unit_of(imp.target)} (layer {dst})")
    return upward + unknown


def lazy_imports(index: ModuleIndex) -> list[str]:
    """Imports of ``rnr`` modules inside function bodies of ``rnr/`` (``if TYPE_CHECKING:`` ones excepted)."""
    return ["  " + describe(imp) for imp in index.all_imports
            if imp.lazy and not imp.type_only and imp.source.startswith("rnr/") and imp.target.split(".")[0] == "rnr"]


def strongly_connected(graph: dict[str, dict[str, Import]]) -> list[list[str]]:
    """Tarjan's strongly connected components of ``graph`` (node -> successor -> the import making the edge),
    iteratively (no recursion limit)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, successors = work[-1]
            for nxt in successors:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph[nxt]))))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    components.append(sorted(component))
    return components


def shortest_cycle(graph: dict[str, dict[str, Import]], members: set[str], start: str) -> list[str]:
    """A shortest cycle through ``start`` within ``members``, as ``[start, ..., start]``."""
    previous: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for nxt in sorted(graph[node]):
                if nxt not in members:
                    continue
                if nxt == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return [*reversed(path), start]
                if nxt not in previous:
                    previous[nxt] = node
                    following.append(nxt)
        frontier = following
    raise AssertionError(f"{start} is on no cycle")


def import_cycles(index: ModuleIndex) -> list[str]:
    """Each cycle (strongly connected component) of the runtime imports (module-level and lazy, not
    ``TYPE_CHECKING``) between the modules of ``rnr/``: its modules, a shortest cycle, every import inside it."""
    graph: dict[str, dict[str, Import]] = {name: {} for name in index.files if name.split(".")[0] == "rnr"}
    for imp in index.all_imports:
        importer = index.name_of(imp.source)
        if importer in graph and imp.target in graph and not imp.type_only:
            graph[importer].setdefault(imp.target, imp)
    cycles = []
    for component in strongly_connected(graph):
        members = set(component)
        if len(component) == 1 and component[0] not in graph[component[0]]:
            continue
        cycle = shortest_cycle(graph, members, component[0])
        lines = [f"  cycle between {len(component)} modules: {', '.join(component)}",
                 "    e.g. " + " -> ".join(cycle)]
        lines += [f"    {graph[a][b].where}: `{graph[a][b].statement}` imports {b}"
                  f"{' (lazy)' if graph[a][b].lazy else ''}"
                  for a in component for b in sorted(graph[a]) if b in members]
        cycles.append("\n".join(lines))
    return cycles


def test_every_package_is_in_the_layer_table():
    fail_if(unplaced_packages(INDEX), f"packages of rnr/ missing from the layer table, add each to {TABLE}")


def test_rnr_imports_resolve():
    fail_if(unresolved_imports(INDEX), "imports of project modules that do not exist (moved or removed?)")


def test_no_upward_imports():
    fail_if(upward_imports(INDEX),
            f"imports against the layering (a module may import its own layer or lower ones, see {TABLE})")


def test_no_lazy_rnr_imports():
    fail_if(lazy_imports(INDEX), "function-level imports of rnr modules inside rnr/ (move each to the module's "
            "top; if that makes a cycle or an upward import, fix the layering instead)")


def test_no_import_cycles():
    fail_if(import_cycles(INDEX), "import cycles between modules of rnr/, each with every import inside it (break one)")


TOY = {
    "rnr/__init__.py": "from rnr.determinism import seed\n",
    "rnr/determinism.py": "import os\n",
    "rnr/mapping/__init__.py": "from .fusion import GlobalMap\n",
    "rnr/mapping/fusion.py": "from rnr.mapping import weights\nGlobalMap = 1\n",
    "rnr/mapping/weights.py": "from .. import mapping\nfrom ..config import Config\n",
    "rnr/config.py": "import numpy\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                     "    from rnr.evaluation import recon\nConfig = 1\n",
    "rnr/evaluation/__init__.py": "",
    "rnr/evaluation/recon.py": "from rnr import mapping\nimport rnr.stray\n"
                               "def f():\n    from rnr.config import Config\n    import torch\n",
    "rnr/stray.py": "from stages import _common\n",
    "stages/__init__.py": "import rnr\n",
    "stages/_common.py": "",
}
"""A toy tree with one of each problem, to check that the analysis sees them."""


def test_the_analysis_finds_each_kind_of_problem(tmp_path):
    for rel, text in TOY.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    index = ModuleIndex(tmp_path)
    assert index.is_package("rnr") and index.is_package("rnr.mapping") and index.is_package("stages")
    assert {imp.target for imp in index.imports("rnr.mapping.weights")} == {"rnr.mapping", "rnr.config"}
    assert unplaced_packages(index) == ["  rnr.stray (rnr/stray.py)"]
    assert unresolved_imports(index) == []
    assert upward_imports(index) == [
        "  rnr/config.py:4: `from rnr.evaluation import recon` imports rnr.evaluation.recon: rnr.config (layer 4) "
        "must not import rnr.evaluation (layer 1)",
        "  rnr/evaluation/recon.py:2: `import rnr.stray` imports rnr.stray: package rnr.stray is not in "
        f"{TABLE}, add it"]
    assert lazy_imports(index) == ["  rnr/evaluation/recon.py:4: `from rnr.config import Config` imports rnr.config"]
    (cycle,) = import_cycles(index)
    assert cycle.splitlines()[:2] == [
        "  cycle between 3 modules: rnr.mapping, rnr.mapping.fusion, rnr.mapping.weights",
        "    e.g. rnr.mapping -> rnr.mapping.fusion -> rnr.mapping.weights -> rnr.mapping"]
    closure = index.closure(["stages._common"])
    assert set(closure) == {"stages", "stages._common", "rnr", "rnr.determinism"}
    closure = index.closure(["rnr.evaluation.recon"])
    assert "rnr.config" in closure and "rnr.stray" in closure and "stages._common" in closure


@pytest.mark.parametrize("module", ["rnr", "rnr.mapping", "stages"])
def test_index_sees_the_packages(module):
    """Guards the analysis on the real tree: the package ``__init__`` files are modules of the index."""
    assert INDEX.is_package(module)
