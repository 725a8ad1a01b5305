"""Every stage of ``dvc.yaml`` (and of ``studies/*/dvc.yaml``) lists the code it runs: each file of the
transitive closure of project-local imports (``rnr/``, ``stages/``) of the stage's script must be covered by
one of its ``deps`` (the file itself or a folder above it), else ``dvc repro`` misses code changes.

Checked statically (``ast``, see ``tests/import_closure.py``).  The closure holds what Python runs: the
script, the packages above every imported module (``import rnr.mapping.fusion`` runs ``rnr/__init__.py`` and
``rnr/mapping/__init__.py``), and the imports inside functions too; ``if TYPE_CHECKING:`` imports are left
out.  ``matrix:`` and ``foreach:`` stages are expanded; ``${...}`` is filled from ``item``/``key``, the
``vars`` of the file and its ``params.yaml``; paths are relative to the ``dvc.yaml``'s folder and ``wdir``."""

from __future__ import annotations

import os
import shlex
from pathlib import Path

import pytest
import yaml

from tests.dvc_stages import Stage, covered, expand, module_file, python_entries, repo_relative
from tests.import_closure import REPO, project_index

DVC_FILES = [REPO / "dvc.yaml", *sorted(REPO.glob("studies/*/dvc.yaml"))]
"""The pipeline files checked: the project's and each study's."""

INDEX = project_index()


def stage_closure(stage: Stage) -> tuple[dict[str, str], list[str]]:
    """File (repository-relative) -> why it is in the closure, and the problems finding the scripts."""
    files: dict[str, str] = {}
    problems = []
    for cmd in stage.cmds:
        for kind, target in python_entries(cmd):
            path = module_file(target, stage.wdir) if kind == "-m" else stage.wdir / target
            if path is None or not path.is_file():
                problems.append(f"cannot find the script of `{cmd}`")
                continue
            script = repo_relative(path)
            files.setdefault(script, "the stage's script")
            name = INDEX.name_of(script)
            if kind == "-m" and name is not None:
                if name.endswith(".__main__"):
                    name = name.removesuffix(".__main__")
                closure = INDEX.closure([name])
            elif name is not None:  # run as a file: its own imports, its packages only if imported
                closure = INDEX.closure([], INDEX.imports(name))
            else:  # a script outside rnr/ and stages/ (scripts/, a study's folder)
                closure = INDEX.closure([], INDEX.imports_of_file(Path(script), None))
            for module, via in closure.items():
                why = f"imported at {via.where}" if via else f"the package of {script}"
                files.setdefault(INDEX.path_of(module), why)
    return files, problems


def uncovered(stage: Stage) -> list[str]:
    """The files of the stage's closure that no dep covers (with why each is there), after any problem
    finding its scripts."""
    files, problems = stage_closure(stage)
    deps = [Path(os.path.normpath(stage.wdir / dep)) for dep in stage.deps]
    return problems + [f"{file}  ({why})" for file, why in sorted(files.items()) if not covered(file, deps)]


def report(dvc_file: Path) -> list[str]:
    """One block per stage with uncovered code; expansions with the same findings share a block."""
    blocks: dict[tuple[str, tuple[str, ...]], list[str]] = {}
    for stage in expand(dvc_file):
        findings = uncovered(stage)
        if findings:
            blocks.setdefault((stage.group, tuple(findings)), []).append(stage.name)
    lines = []
    for (_, findings), names in blocks.items():
        lines.append(f"  {', '.join(names)}: {len(findings)} not covered")
        lines += [f"    {finding}" for finding in findings]
    return lines


@pytest.mark.parametrize("dvc_file", DVC_FILES, ids=[repo_relative(f) for f in DVC_FILES])
def test_stage_deps_cover_the_imported_code(dvc_file):
    assert dvc_file.is_file(), f"{repo_relative(dvc_file)} is missing"
    assert list(expand(dvc_file)), f"{repo_relative(dvc_file)} has no stages"
    lines = report(dvc_file)
    if lines:
        pytest.fail(f"{repo_relative(dvc_file)}: code the stages run but their deps do not cover (add each file, "
                    "or a folder above it, to the stage's deps):\n" + "\n".join(lines), pytrace=False)


def test_every_path_a_stage_is_given_is_a_dep_or_an_out_of_it():
    """Stages get their paths from ``cmd`` (``--out data/prepared``): each path argument must be one of the
    stage's deps, outs or params files, or a folder holding some of them, so what the script reads and writes
    is what DVC tracks for it."""
    wrong = []
    for dvc_file in DVC_FILES:
        for stage in expand(dvc_file):
            tracked = [Path(os.path.normpath(stage.wdir / p)) for p in [*stage.deps, *stage.outs, *stage.params_files]]
            for cmd in stage.cmds:
                words = shlex.split(cmd)
                for option, value in zip(words, words[1:], strict=False):
                    if not option.startswith("--") or value.startswith("--"):
                        continue
                    path = Path(os.path.normpath(stage.wdir / value))
                    if not any(path.is_relative_to(t) or t.is_relative_to(path) for t in tracked):
                        wrong.append(f"{stage.name}: {option} {value}")
    assert not wrong, "path arguments that are neither a dep nor an out of their stage:\n" + "\n".join(wrong)


def test_code_deps_exist():
    """A dep under ``rnr/`` or ``stages/`` that is no file or folder (a module moved away) fails ``dvc repro``."""
    stale = []
    for dvc_file in DVC_FILES:
        for stage in expand(dvc_file):
            for dep in stage.deps:
                path = Path(os.path.normpath(stage.wdir / dep))
                rel = repo_relative(path)
                if rel.split("/")[0] in ("rnr", "stages") and not path.exists():
                    stale.append(f"  {repo_relative(dvc_file)}: {stage.name}: {dep}")
    if stale:
        pytest.fail("code deps that do not exist (moved or removed?):\n" + "\n".join(dict.fromkeys(stale)),
                    pytrace=False)


def test_the_expansion_and_the_script_lookup():
    """Guards the analysis: a matrix stage expands with its items filled in, and its script is found."""
    stage = next((s for s in expand(REPO / "dvc.yaml") if "@" in s.name), None)
    assert stage is not None and "${" not in " ".join(stage.cmds), stage
    files, problems = stage_closure(stage)
    assert not problems and any(f.startswith("stages/") for f in files), (files, problems)
    assert list(python_entries("python -u -m stages.x a b && .venv/bin/python stages/y.py --z")) == [
        ("-m", "stages.x"), ("file", "stages/y.py")]


def test_a_study_with_wdir_and_foreach(tmp_path):
    """Guards the analysis: a study's dvc.yaml, paths relative to its folder and its ``wdir``."""
    study = tmp_path / "studies" / "toy"
    study.mkdir(parents=True)
    (study / "params.yaml").write_text("scripts: {main: eval_recon}\n")
    up = os.path.relpath(REPO, study)
    (study / "dvc.yaml").write_text(yaml.safe_dump({"stages": {
        "all": {"foreach": ["a", "b"], "do": {"cmd": "python -m stages.${scripts.main} ${item}", "wdir": up,
                                              "deps": ["rnr", "stages", f"{os.path.relpath(study, REPO)}/x"]}},
        "some": {"cmd": f"python {up}/stages/eval_recon.py", "deps": [f"{up}/stages/eval_recon.py", f"{up}/rnr"]},
        "none": {"cmd": "python -m stages.no_such_stage", "wdir": up, "deps": []},
    }}))
    stages = {stage.name: stage for stage in expand(study / "dvc.yaml")}
    assert sorted(stages) == ["all@a", "all@b", "none", "some"]
    assert stages["all@a"].wdir == REPO and stages["all@a"].cmds == ["python -m stages.eval_recon a"]
    assert uncovered(stages["all@b"]) == []
    findings = uncovered(stages["some"])  # run as a file: stages/__init__.py only through its imports
    assert findings and all(f.startswith("stages/") for f in findings), findings
    assert uncovered(stages["none"]) == ["cannot find the script of `python -m stages.no_such_stage`"]
