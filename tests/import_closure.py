"""Static (``ast``) import analysis of the project-local packages ``rnr`` and ``stages``, shared by
``tests/test_import_graph.py`` and ``tests/test_dvc_deps.py``.  Nothing here imports a project module.

Conventions:

* a module is a ``.py`` file under ``rnr/`` or ``stages/``; a package's ``__init__.py`` is the module named
  after the package (``rnr/mapping/__init__.py`` is ``rnr.mapping``, ``rnr/__init__.py`` is ``rnr``);
* ``import a.b.c`` imports ``a.b.c``; ``from a.b import c`` imports ``a.b.c`` when that is a module, else the
  name ``c`` of ``a.b`` (so ``a.b``); relative imports are resolved against the importing module's package;
* only imports whose top-level package is ``rnr`` or ``stages`` are kept;
* each import records whether it is *lazy* (inside a function body) or *type-only* (inside
  ``if TYPE_CHECKING:``, never executed).
"""

from __future__ import annotations

import ast
from collections import deque
from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LOCAL_TOPS = ("rnr", "stages")
"""The project-local top-level packages: imports of anything else (torch, numpy, ...) are ignored."""


@dataclass(frozen=True)
class Import:
    """One imported project module, as found in ``source`` at ``line``."""

    source: str
    """The importing file, relative to the repository root (``rnr/mapping/fusion.py``)."""
    line: int
    target: str
    """The imported module's dotted name (it may not exist: see :meth:`ModuleIndex.exists`)."""
    statement: str
    """The statement as written (``from rnr.mapping import GlobalMap``), for messages."""
    lazy: bool
    """Inside a function body: run at call time, not at import time."""
    type_only: bool
    """Inside ``if TYPE_CHECKING:``: never run."""

    @property
    def where(self) -> str:
        return f"{self.source}:{self.line}"


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def module_name(relpath: Path) -> str:
    """``rnr/mapping/fusion.py`` -> ``rnr.mapping.fusion``; ``rnr/mapping/__init__.py`` -> ``rnr.mapping``."""
    parts = list(relpath.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def parents(name: str) -> list[str]:
    """The packages Python imports before ``name``: ``a.b.c`` -> ``[a, a.b]``."""
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


class ModuleIndex:
    """The modules under ``root/<top>/`` for each of ``tops`` and their project-local imports."""

    def __init__(self, root: Path = REPO, tops: tuple[str, ...] = LOCAL_TOPS):
        self.root = root
        self.tops = tops
        self.files: dict[str, Path] = {}
        """Dotted module name -> file, relative to ``root``."""
        for top in tops:
            for path in sorted((root / top).rglob("*.py")):
                rel = path.relative_to(root)
                if "__pycache__" not in rel.parts:
                    self.files[module_name(rel)] = rel
        self._by_file = {str(rel): name for name, rel in self.files.items()}
        self._imports: dict[str, list[Import]] = {}

    def exists(self, name: str) -> bool:
        return name in self.files

    def is_package(self, name: str) -> bool:
        rel = self.files.get(name)
        return rel is not None and rel.name == "__init__.py"

    def name_of(self, relpath: str | Path) -> str | None:
        """The module name of a file relative to ``root``, or ``None`` if it is not one of the modules."""
        return self._by_file.get(str(Path(relpath)))

    def path_of(self, name: str) -> str:
        return str(self.files[name])

    def is_local(self, name: str) -> bool:
        return name.split(".")[0] in self.tops

    def imports(self, name: str) -> list[Import]:
        """The project-local imports of module ``name`` (cached)."""
        if name not in self._imports:
            rel = self.files[name]
            package = name if rel.name == "__init__.py" else name.rpartition(".")[0]
            self._imports[name] = self.imports_of_file(rel, package)
        return self._imports[name]

    def imports_of_file(self, rel: Path, package: str | None) -> list[Import]:
        """The project-local imports of the file ``root/rel``; ``package`` anchors its relative imports
        (``None``: a script run as ``__main__``, where a relative import is an error and is skipped)."""
        source = (self.root / rel).read_text(encoding="utf-8")
        tree = ast.parse(source, filename=str(rel))
        found: list[Import] = []

        def visit(node: ast.AST, lazy: bool, type_only: bool) -> None:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for target in self._targets(node, package):
                    if self.is_local(target):
                        statement = ast.get_source_segment(source, node) or ast.unparse(node)
                        found.append(Import(str(rel), node.lineno, target, " ".join(statement.split()),
                                            lazy, type_only))
                return
            if isinstance(node, ast.If) and _is_type_checking(node.test):
                for child in node.body:
                    visit(child, lazy, True)
                for child in node.orelse:
                    visit(child, lazy, type_only)
                return
            inner = lazy or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            for child in ast.iter_child_nodes(node):
                visit(child, inner, type_only)

        visit(tree, False, False)
        return found

    def _targets(self, node: ast.Import | ast.ImportFrom, package: str | None) -> list[str]:
        if isinstance(node, ast.Import):
            return [alias.name for alias in node.names]
        if node.level:
            if package is None:
                return []
            parts = package.split(".") if package else []
            if node.level - 1 > len(parts):
                return []
            parts = parts[: len(parts) - (node.level - 1)]
            base = ".".join(parts + ([node.module] if node.module else []))
        else:
            base = node.module or ""
        targets = []
        for alias in node.names:
            sub = f"{base}.{alias.name}" if base else alias.name
            target = sub if alias.name != "*" and self.exists(sub) else base
            if target and target not in targets:
                targets.append(target)
        return targets

    @cached_property
    def all_imports(self) -> list[Import]:
        return [imp for name in self.files for imp in self.imports(name)]

    def closure(self, roots: list[str], root_imports: list[Import] = ()) -> dict[str, Import | None]:
        """Every module that running ``roots`` can execute: the roots, the packages above each module, and
        what they import, transitively (lazy imports included, ``TYPE_CHECKING`` imports and imports of
        modules that do not exist skipped).  ``root_imports``: extra first-level imports (of a script that is
        not one of the modules).  Returns module -> the import that first reached it (``None`` for a root
        or a parent package reached implicitly)."""
        reached: dict[str, Import | None] = {}
        queue: deque[str] = deque()

        def add(name: str, via: Import | None) -> None:
            for pkg in parents(name):
                if pkg not in reached and self.exists(pkg):
                    reached[pkg] = via
                    queue.append(pkg)
            if name not in reached and self.exists(name):
                reached[name] = via
                queue.append(name)

        for name in roots:
            add(name, None)
        for imp in root_imports:
            if not imp.type_only:
                add(imp.target, imp)
        while queue:
            for imp in self.imports(queue.popleft()):
                if not imp.type_only:
                    add(imp.target, imp)
        return reached


@cache
def project_index() -> ModuleIndex:
    """The index of this repository, parsed once per test session."""
    return ModuleIndex()
