"""Print, or write into dvc.yaml, each stage's code deps: the project files its script imports (transitively).

    python scripts/dvc_code_deps.py            # print the code deps of every stage of dvc.yaml
    python scripts/dvc_code_deps.py --write    # replace the code deps (rnr/, stages/) in dvc.yaml with them

A package folder stands for its files when the stage imports every module of it (``rnr/config``); otherwise
the files are listed one by one, so a change to a module a stage does not run leaves it cached.  Data, model
and report deps are kept as they are.  tests/test_dvc_deps.py checks the result.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.import_closure import project_index  # noqa: E402

CODE = ("rnr/", "stages/")


def is_code(dep: str) -> bool:
    """A dep this script manages: a module under rnr/ or stages/, or a package folder (data folders are kept)."""
    path = REPO / dep
    return dep.startswith(CODE) and (dep.endswith(".py") or (path / "__init__.py").is_file() or not path.exists())


def code_deps(index, script: str) -> list[str]:
    """Sorted deps (files or whole package folders) covering the import closure of ``script`` (a module name)."""
    files = sorted({index.path_of(m) for m in index.closure([script])})
    by_dir: dict[str, set[str]] = {}
    for f in files:
        by_dir.setdefault(str(Path(f).parent), set()).add(f)
    out = []
    for folder, used in sorted(by_dir.items()):
        every = {str(p.relative_to(REPO)) for p in (REPO / folder).glob("*.py") if p.name != "__main__.py"}
        if folder not in ("rnr", "stages") and used >= every:
            out.append(folder)
        else:
            out.extend(sorted(used))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    index = project_index()
    text = (REPO / "dvc.yaml").read_text()
    lines = text.split("\n")
    out_lines, i = [], 0
    script = None
    while i < len(lines):
        line = lines[i]
        m = re.match(r"\s*(?:cmd: )?(?:>-\s*)?python -m (stages\.\w+)", line)  # one-line or folded cmd
        if m and (line.lstrip().startswith("cmd:") or lines[i - 1].rstrip().endswith("cmd: >-")):
            script = m.group(1)
        dm = re.match(r"(\s*)deps:\s*$", line)
        if dm and script:
            indent = dm.group(1) + "  "
            out_lines.append(line)
            i += 1
            kept = []
            while i < len(lines) and lines[i].startswith(indent + "- "):
                dep = lines[i].strip()[2:]
                if not is_code(dep):
                    kept.append(lines[i])
                i += 1
            deps = code_deps(index, script)
            print(f"{script}: {len(deps)} code deps")
            out_lines += kept + [f"{indent}- {d}" for d in deps]
            script = None
            continue
        out_lines.append(line)
        i += 1
    if args.write:
        (REPO / "dvc.yaml").write_text("\n".join(out_lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
