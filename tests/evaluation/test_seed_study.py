"""The seed study (studies/seed_study): its statistics over seeds, its stages on a tiny project, and every study's
dvc.yaml parsing with DVC, its deps existing and covering the code its stages run."""

import contextlib
import importlib
import io
import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

from rnr.config import ConfigError, from_dict
from rnr.errors import DataError
from rnr.model import Variant
from studies.common import SEED_AND_VARIANT, run_study_stage, study_params, variant_from_tag, with_changes
from studies.seed_study.stats import markdown, mean_std, paired, read_results, result_paths, summarise, t_interval
from tests.conftest import REPO
from tests.dvc_stages import covered, expand, python_entries
from tests.import_closure import ModuleIndex
from tests.reliability.tiny_project import make_project, tiny_frames

STUDY_FILES = sorted(REPO.glob("studies/*/dvc.yaml"))


@pytest.mark.parametrize("values", [[0.5, 1.0, 0.9], [2.0, -1.0], [0.1 * k for k in range(11)] + [5.0]])
def test_the_interval_is_scipys_student_t_interval(values):
    a = np.asarray(values)
    expected = stats.t.interval(0.95, a.size - 1, loc=a.mean(), scale=stats.sem(a))
    assert t_interval(values) == pytest.approx(expected)
    assert t_interval([1.0]) is None
    assert t_interval([1.0, 1.0, 1.0]) == (1.0, 1.0)  # no spread: a point


def test_paired_differences_are_seed_by_seed():
    d = paired([17.5, 19.0, 16.9], [17.0, 18.0, 16.0])
    assert d["values"] == pytest.approx([0.5, 1.0, 0.9]) and d["wins"] == 3 and d["n"] == 3
    assert d["mean"] == pytest.approx(0.8) and d["std"] == pytest.approx(np.std([0.5, 1.0, 0.9], ddof=1))
    assert d["ci95"] == pytest.approx(list(t_interval([0.5, 1.0, 0.9])))
    with pytest.raises(ValueError):
        paired([1.0, 2.0], [1.0])  # seeds must pair up
    assert mean_std([3.0])["std"] is None


def _write_results(results: Path, seed: int, tag: str, full: float, seen: float, saturated: float | None = None):
    eval_path, train_path = result_paths(results, seed, tag)
    eval_path.parent.mkdir(parents=True, exist_ok=True)
    eval_path.write_text(json.dumps({"train_seed": seed, "seen": {"psnr": seen, "ssim": 0.5, "frames": 12},
                                     "full": {"psnr": full, "ssim": 0.4, "frames": 12, "map_gain_db": full - 11.0}}))
    train_blob = {"train_seed": seed} | ({} if saturated is None else {"logit_saturated": saturated, "logit_std": 0.25})
    train_path.write_text(json.dumps(train_blob))


def test_summary_over_seeds_and_the_table(tmp_path):
    full = {"false_false": [17.0, 18.0, 16.0], "true_true": [17.5, 19.0, 16.9]}
    for i, seed in enumerate((0, 1, 2)):
        for tag, values in full.items():
            _write_results(tmp_path, seed, tag, values[i], values[i] + 0.1 * (tag == "true_true"),
                           saturated=0.5 if tag == "true_true" else None)
    summary = summarise(read_results(tmp_path, [0, 1, 2], ["true_true", "false_false"]))
    assert summary["train_seeds"] == [0, 1, 2] and list(summary["variants"]) == ["false_false", "true_true"]
    tt = summary["variants"]["true_true"]
    assert tt["full_psnr"]["mean"] == pytest.approx(np.mean(full["true_true"]))
    assert tt["full_psnr"]["std"] == pytest.approx(np.std(full["true_true"], ddof=1))
    assert tt["logit_saturated"]["values"] == [0.5, 0.5, 0.5] and "logit_std" not in summary["variants"]["false_false"]
    vs = summary["vs_rnr_map"]["true_true"]
    assert vs["full_psnr"]["values"] == pytest.approx([0.5, 1.0, 0.9])
    assert vs["seen_psnr"]["values"] == pytest.approx([0.6, 1.1, 1.0])
    assert vs["full_psnr"]["ci95"] == pytest.approx(list(stats.t.interval(
        0.95, 2, loc=0.8, scale=stats.sem([0.5, 1.0, 0.9]))))
    text = markdown(summary, 600)
    assert "each seed one 600-step training" in text
    assert "| RNR-Map++ (weight + PE) | 17.80 ± 1.08 | 17.50 / 19.00 / 16.90 |" in text
    assert "+0.50 / +1.00 / +0.90" in text and "3 of 3" in text and "50% (0.25) / 50% (0.25)" in text
    one = summarise(read_results(tmp_path, [1], ["false_false", "true_true"]))
    assert one["vs_rnr_map"]["true_true"]["full_psnr"]["ci95"] is None and "n/a (one seed)" in markdown(one, 600)


def test_results_must_exist_and_be_of_their_seed(tmp_path):
    with pytest.raises(DataError, match="seed0/eval_recon_false_false.json: missing"):
        read_results(tmp_path, [0], ["false_false"])
    _write_results(tmp_path, 0, "false_false", 17.0, 17.0)
    eval_path, _ = result_paths(tmp_path, 0, "false_false")
    shutil.copytree(eval_path.parent, tmp_path / "seed4")
    with pytest.raises(DataError, match="train_seed is 0, expected 4"):
        read_results(tmp_path, [4], ["false_false"])


def test_the_axis_is_changed_in_memory_and_checked():
    cfg = from_dict({})
    assert with_changes(cfg, {"train_seed": 3}).train_seed == 3 and cfg.train_seed == 0
    changed = with_changes(cfg, {"train_autoencoder.steps": 1200})
    assert changed.train_autoencoder.steps == 1200 and changed.train_autoencoder.lr == cfg.train_autoencoder.lr
    for key, value, error in (("train_sed", 1, "no such param"), ("train_autoencoder", 1, "a section"),
                              ("train_autoencoder.steps", 0, "out of range")):
        with pytest.raises(ConfigError, match=error):
            with_changes(cfg, {key: value})
    assert variant_from_tag("true_false") == Variant(weight=True, pe=False)
    with pytest.raises(ConfigError, match="unknown variant"):
        variant_from_tag("true_maybe")


def test_the_studys_own_params_are_lists(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "studies" / "toy").mkdir(parents=True)
    (tmp_path / "studies" / "toy" / "params.yaml").write_text("seeds: [0, 1]\nbad: [1, 1]\nflags: [true]\n")
    assert study_params("toy", {"seeds": int}) == {"seeds": [0, 1]}
    for key in ("bad", "flags", "missing"):
        with pytest.raises(ConfigError, match=key):
            study_params("toy", {key: int})


def test_a_stage_parses_its_arguments_and_reports_errors_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "params.yaml").write_text("train_seed: 0\n")
    seen = []
    run_study_stage("studies.x", lambda cfg, train_seed, variant: seen.append((train_seed, variant)) or "ok", None,
                    SEED_AND_VARIANT, ["2", "true_false"])
    assert seen == [(2, Variant(True, False))] and capsys.readouterr().out == "x: ok\n"
    with pytest.raises(SystemExit) as stop:
        run_study_stage("studies.x", lambda cfg, train_seed, variant: "", None, SEED_AND_VARIANT, ["2", "maybe"])
    assert stop.value.code == 2 and "unknown variant 'maybe'" in capsys.readouterr().err

    def broken(cfg):
        raise DataError("data/resized/index.json: missing")

    with pytest.raises(SystemExit) as stop:
        run_study_stage("studies.x", broken, argv=[])
    assert stop.value.code == 2 and capsys.readouterr().err == "x: error: data/resized/index.json: missing\n"


def run_study(project: Path, study: str, params: str) -> list[str]:
    """Every stage of ``studies/<study>/dvc.yaml`` in its order, in process, with the command line the dvc.yaml gives
    it, on ``project`` with the study's params ``params``: the summaries the stages print."""
    folder = project / "studies" / study
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(REPO / "studies" / study / "dvc.yaml", folder / "dvc.yaml")
    (folder / "params.yaml").write_text(params)
    lines = []
    for stage in expand(folder / "dvc.yaml"):
        assert stage.wdir == project and len(stage.cmds) == 1, stage
        words = shlex.split(stage.cmds[0])
        assert words[:2] == ["python", "-m"], stage.cmds
        script = importlib.import_module(words[2])
        with contextlib.redirect_stdout(io.StringIO()) as out:
            run_study_stage(words[2], script.main, None, script.ARGUMENTS, words[3:])
        lines.append(out.getvalue())
    return lines


def test_the_stages_on_a_tiny_project(tmp_path, monkeypatch):
    """train -> eval_recon -> aggregate of two seeds and two variants as studies/seed_study/dvc.yaml runs them, in
    process (seconds)."""
    project = make_project(tmp_path / "p", {"train": [tiny_frames(11)], "test": [tiny_frames(12)]},
                           {"train_autoencoder": {"steps": 3}})
    monkeypatch.chdir(project)
    lines = run_study(project, "seed_study", "train_seeds: [0, 1]\nvariants: [false_false, true_true]\n")
    assert len(lines) == 9 and "2 seeds; true_true" in lines[-1]
    study = Path("studies/seed_study")
    a, b = (study / "models" / f"seed{s}" / "true_true.pt" for s in (0, 1))
    assert a.read_bytes() != b.read_bytes()  # another train_seed, another model
    assert json.loads((study / "results/seed1/train_true_true.json").read_text())["train_seed"] == 1
    summary = json.loads((study / "summary.json").read_text())
    assert summary["train_seeds"] == [0, 1] and summary["train_autoencoder_steps"] == 3
    assert summary["vs_rnr_map"]["true_true"]["full_psnr"]["n"] == 2
    assert "| RNR-Map (no weight, no PE) |" in (study / "recon_seeds.md").read_text()


# --- every study's pipeline --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def dvc_index(tmp_path_factory):
    """DVC's own reading of the pipelines: the dvc.yaml and params files copied into a fresh DVC repository."""
    from dvc.repo import Repo

    root = tmp_path_factory.mktemp("pipelines")
    for path in [REPO / "dvc.yaml", REPO / "params.yaml", *STUDY_FILES,
                 *(f.with_name("params.yaml") for f in STUDY_FILES)]:
        if path.is_file():
            (root / path.relative_to(REPO)).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(path, root / path.relative_to(REPO))
    subprocess.run(["git", "init", "-q", str(root)], check=True)
    subprocess.run([sys.executable, "-m", "dvc", "init", "-q"], cwd=root, check=True)
    return root, Repo(str(root))


@pytest.mark.parametrize("dvc_file", STUDY_FILES, ids=[f.parent.name for f in STUDY_FILES])
def test_each_study_pipeline_parses_and_its_deps_exist(dvc_index, dvc_file):
    root, repo = dvc_index
    rel = dvc_file.relative_to(REPO)
    stages = repo.stage.collect(str(root / rel))  # DVC's parser, interpolation and matrix/foreach expansion
    names = {s.addressing.split(":")[-1] for s in stages}
    assert names == {s.name for s in expand(dvc_file)}, "DVC and tests/test_dvc_deps.py expand it alike"
    produced = [Path(str(o.fs_path)) for s in repo.index.stages for o in s.outs]
    missing = []
    for stage in stages:
        assert Path(stage.wdir) == root, f"{stage}: runs from the repository root (wdir: ../..)"
        for dep in stage.deps:
            path = Path(os.path.normpath(dep.fs_path))
            if any(path == out or path.is_relative_to(out) or out.is_relative_to(path) for out in produced):
                continue  # another stage's output (this study's, or the main pipeline's)
            if not (REPO / os.path.relpath(path, root)).exists():
                missing.append(f"{stage.addressing}: {os.path.relpath(path, root)}")
        for out in stage.outs:
            assert Path(str(out.fs_path)).is_relative_to(root / rel.parent), f"{stage}: {out} is outside its folder"
    assert not missing, "deps that are neither in the repository nor any stage's output:\n" + "\n".join(missing)


@pytest.mark.parametrize("dvc_file", STUDY_FILES, ids=[f.parent.name for f in STUDY_FILES])
def test_each_study_stage_lists_the_study_modules_it_imports(dvc_file):
    """tests/test_dvc_deps.py follows rnr/ and stages/ imports; this follows the studies' own modules too."""
    index = ModuleIndex(REPO, ("rnr", "stages", "studies"))
    problems = []
    for stage in expand(dvc_file):
        deps = [Path(os.path.normpath(stage.wdir / d)) for d in stage.deps]
        for cmd in stage.cmds:
            for kind, target in python_entries(cmd):
                assert kind == "-m", f"{stage.name}: run the study's scripts as modules (python -m studies...)"
                problems += [f"{stage.name}: {index.path_of(m)}" for m in index.closure([target])
                             if not covered(index.path_of(m), deps)]
    assert not problems, "not covered by the stage's deps:\n" + "\n".join(problems)


def test_the_study_params_hold_the_axes():
    seeds = yaml.safe_load((REPO / "studies/seed_study/params.yaml").read_text())
    assert seeds["train_seeds"] == [0, 1, 2] and {"false_false", "true_true"} <= set(seeds["variants"])
