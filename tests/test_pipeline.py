"""The smoke pipeline: configs/smoke.yaml applied in a temporary copy, then `dvc repro` on every stage.

This is the CI's end-to-end check: real DVC, real stages, real files. A second `dvc repro` must
find nothing to reproduce.
"""

import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rnr.config import apply_overlay
from rnr.data.store import load_scene
from tests.conftest import REPO

pytestmark = pytest.mark.pipeline

SKIP = {".venv", ".git", ".pytest_cache", ".ruff_cache", ".hypothesis", "__pycache__"}
SKIP_TOP = {"data", "models", "checkpoints", "runs", "studies"}  # outputs; studies: pipelines of their own


def copy_project(dest: Path) -> Path:
    """A clean working copy of the project: sources, params, dvc.yaml, .dvc/config (no caches)."""
    def ignore(directory, names):
        rel = Path(directory).relative_to(REPO)
        skip = {n for n in names if n in SKIP or n.endswith(".egg-info")}
        if rel == Path("."):
            skip |= SKIP_TOP & set(names)
        if rel == Path(".dvc"):
            skip |= {"cache", "tmp"}
        return skip

    shutil.copytree(REPO, dest, ignore=ignore)
    shared = dest.parent / "shared"  # the real fixtures beside the clone, where params.yaml finds them (../shared)
    if not shared.exists():
        shared.symlink_to(REPO.parent / "shared", target_is_directory=True)
    (dest / "dvc.lock").unlink(missing_ok=True)
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)
    return dest


def dvc(project: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, DVC_NO_ANALYTICS="1", PYTHONPATH=str(project))
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"  # stages' `python` = this one
    return subprocess.run([sys.executable, "-m", "dvc", *args], cwd=project, env=env,
                          capture_output=True, text=True, timeout=1800)


@pytest.fixture(scope="module")
def smoke_project(tmp_path_factory):
    project = copy_project(tmp_path_factory.mktemp("smoke") / "project")
    apply_overlay(project / "configs" / "smoke.yaml", project / "params.yaml")
    first = dvc(project, "repro")
    assert first.returncode == 0, f"dvc repro failed:\n{first.stdout}\n{first.stderr}"
    return project, first


def test_smoke_repro_runs_every_stage(smoke_project):
    project, first = smoke_project
    stages = yaml.safe_load((project / "dvc.yaml").read_text())["stages"]
    for name in stages:
        assert f"Running stage '{name}" in first.stdout, f"stage {name} did not run:\n{first.stdout}"
    manifest = json.loads((project / "data/prepared/manifest.json").read_text())
    assert manifest["summary"]["train"]["scenes"] == 2 and manifest["summary"]["test"]["scenes"] == 1
    index = json.loads((project / "data/resized/index.json").read_text())
    for split in ("train", "test"):
        for entry in index["splits"][split]["scenes"]:
            scene = load_scene(project / "data/resized" / split / entry["file"])
            assert scene.K[0, 0] == scene.K[1, 1] == 128.0
            assert len(scene.map_frames) >= 1
    metrics = json.loads((project / "reports/stages/resize.json").read_text())
    assert metrics["frames"] == sum(s["frames_kept"] for s in
                                    (manifest["summary"]["train"], manifest["summary"]["test"]))


def test_the_real_scenes_are_evaluated_and_reported(smoke_project):
    """eval_real@0 and @1: the two shared fixtures (data.real), capped at eval_real.max_frames frames each, with
    Tables I and II in metrics.json under real.<scene> and in the README."""
    project, _ = smoke_project
    metrics = json.loads((project / "reports/metrics.json").read_text())["real"]
    assert set(metrics) == {"scene_sun3d_studyroom", "hololens_office"}
    # 24 evenly strided frames each; one of SUN3D's (frame 17) has the -inf pose its README describes and is dropped
    frames = {"scene_sun3d_studyroom": 23, "hololens_office": 24}
    for scene, m in metrics.items():
        data = json.loads((project / f"reports/real/{scene}.json").read_text())
        assert data["frames"] == frames[scene] and data["gravity"]["mode"] == "auto"
        assert set(m["localization"]) == {"rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf", "map_centre"}
        assert m["recon"]["oracle"]["full"]["psnr"] > 0 and "psnr" in m["recon"]["true_true"]["full"]
        for figure in (f"real_{scene}.png", f"real_{scene}_tracks.png"):
            assert (project / "reports/figures" / figure).stat().st_size > 10_000
    readme = (project / "reports/README.md").read_text()
    assert "## Real scenes: Tables I and II" in readme and "](figures/real_hololens_office_tracks.png)" in readme


def test_second_repro_has_nothing_to_do(smoke_project):
    project, _ = smoke_project
    second = dvc(project, "repro")
    assert second.returncode == 0, second.stderr
    assert "Running stage" not in second.stdout, second.stdout
    status = dvc(project, "status", "--json")
    assert status.returncode == 0 and json.loads(status.stdout or "{}") == {}, status.stdout


def test_a_pulled_workspace_without_checkpoints_retrains_nothing(smoke_project):
    """Training checkpoints are cached outputs: a workspace that lacks them (a clone after `dvc pull`, the
    copy `dvc exp run --temp` runs in) gets them back from the cache, and no training stage is stale.
    (Uncached, their absence made DVC retrain all six training stages.)"""
    project, _ = smoke_project
    checkpoints = sorted((project / "checkpoints").rglob("*.ckpt"))
    assert len(checkpoints) == 6, checkpoints
    before = {c: c.read_bytes() for c in checkpoints}
    shutil.rmtree(project / "checkpoints")
    status = dvc(project, "status", "--json")
    assert status.returncode == 0 and any(k.startswith("train_") for k in json.loads(status.stdout or "{}"))
    checkout = dvc(project, "checkout")
    assert checkout.returncode == 0, checkout.stderr
    assert {c: c.read_bytes() for c in checkpoints} == before
    status = dvc(project, "status", "--json")
    assert status.returncode == 0 and json.loads(status.stdout or "{}") == {}, status.stdout


DOWNSTREAM_OF_PROPOSED = {"check_params", "train_localizer@proposed", "eval_localization", "eval_real@0",
                          "eval_real@1", "replay_jackal", "replay_real_bag", "navigate", "bench", "report"}
"""What `dvc exp run -S weight=false` re-runs: the stages that use the proposed model (bench times its configuration;
report reads all of params.yaml).  Table I's stages and the rnr_map localizer stay cached."""


def test_switching_the_proposed_model_stales_only_its_downstream_stages(smoke_project):
    """`-S weight=false` and `-S pe=false` leave the autoencoders, Table I and the rnr_map localizer cached (before
    2026-12-23 train_localizer@rnr_map re-ran too: every localization stage listed all four autoencoders and the
    top-level weight/pe)."""
    project, _ = smoke_project
    params = project / "params.yaml"
    original = params.read_text()
    try:
        for key in ("weight", "pe"):
            edited, count = re.subn(rf"^{key}: true\b", f"{key}: false", original, flags=re.M)
            assert count == 1, f"params.yaml has no top-level '{key}: true'"
            params.write_text(edited)
            status = dvc(project, "status", "--json")
            assert status.returncode == 0, status.stderr
            assert set(json.loads(status.stdout or "{}")) == DOWNSTREAM_OF_PROPOSED, (key, status.stdout)
    finally:
        params.write_text(original)
    assert json.loads(dvc(project, "status", "--json").stdout or "{}") == {}


def test_a_bad_param_stops_the_pipeline_before_any_output_is_removed(smoke_project):
    """``weight: maybe`` (what ``dvc exp run -S weight=maybe`` writes) fails in check_params, naming the key,
    before DVC removes the outputs of a stage that would fail on it (before 2026-12-23 it failed inside
    train_localizer@proposed after DVC had deleted ``models/localizer/proposed.pt``)."""
    project, _ = smoke_project
    params = project / "params.yaml"
    original = params.read_text()
    kept = {p: p.read_bytes() for p in (project / "models/localizer/proposed.pt", project / "reports/replay.json")}
    try:
        edited, count = re.subn(r"^weight: true\b", "weight: maybe", original, flags=re.M)
        assert count == 1
        params.write_text(edited)
        run = dvc(project, "repro")
        assert run.returncode != 0
        assert "check_params: error" in run.stderr and "weight: expected true or false" in run.stderr, run.stderr
        assert "Running stage 'train_localizer" not in run.stdout, run.stdout
        assert {p: p.read_bytes() for p in kept} == kept
    finally:
        params.write_text(original)
    assert dvc(project, "repro").returncode == 0
    assert json.loads(dvc(project, "status", "--json").stdout or "{}") == {}


def test_an_evaluation_only_key_leaves_every_training_stage_cached(smoke_project):
    """Params by lifecycle: the RR radius (``eval_localization.success_m``) re-runs the stages that evaluate with
    it and the report, never a training stage (before 2026-12-23 it sat in ``localization`` with the localizers'
    training keys, and changing it retrained both localizers)."""
    project, _ = smoke_project
    params = project / "params.yaml"
    original = params.read_text()
    try:
        edited, count = re.subn(r"^(eval_localization:\n(?:  .*\n)*?)  success_m: [0-9.]+", r"\1  success_m: 0.25",
                                original, flags=re.M)
        assert count == 1, "params.yaml has no eval_localization.success_m"
        params.write_text(edited)
        status = dvc(project, "status", "--json")
        assert status.returncode == 0, status.stderr
        stale = set(json.loads(status.stdout or "{}"))
        assert stale == {"check_params", "eval_localization", "eval_real@0", "eval_real@1", "replay_jackal",
                         "replay_real_bag", "report"}, status.stdout
    finally:
        params.write_text(original)
    assert json.loads(dvc(project, "status", "--json").stdout or "{}") == {}


TIMING_KEY = re.compile(r"(^|_)(ms|seconds|hz)$|^bench$|_ms_|threads|seconds_per|_per_s$|^reports/bench\.json$")
"""Metrics that are wall times (or derived from them, like the whole bench section and the bench stage's whole
reports/bench.json, or a rate like frames per second): not reproducible."""


def without_timings(metrics):
    """``metrics`` (nested dicts and lists) without the keys that hold wall times."""
    if isinstance(metrics, dict):
        return {k: without_timings(v) for k, v in metrics.items() if not TIMING_KEY.search(k)}
    if isinstance(metrics, list):
        return [without_timings(v) for v in metrics]
    return metrics


def report_jsons(project: Path) -> list[str]:
    """Every JSON file under reports/ that a stage wrote in this run: dvc.lock's outs (metrics.json, details.json,
    the stage JSONs of reports/ and reports/stages/; not the scripts' files that the copy of the project holds)."""
    lock = yaml.safe_load((project / "dvc.lock").read_text())["stages"]
    return sorted({o["path"] for stage in lock.values() for o in stage.get("outs", [])
                   if o["path"].startswith("reports/") and o["path"].endswith(".json")})


def test_two_seeded_smoke_runs_give_the_same_metrics(smoke_project, tmp_path_factory):
    """Every number the two runs wrote agrees but the wall times: reports/metrics.json (the headline) and every
    other JSON of reports/ (details.json and each stage's own)."""
    project, _ = smoke_project
    again = copy_project(tmp_path_factory.mktemp("smoke_again") / "project")
    apply_overlay(again / "configs" / "smoke.yaml", again / "params.yaml")
    run = dvc(again, "repro")
    assert run.returncode == 0, f"dvc repro failed:\n{run.stdout}\n{run.stderr}"
    files = report_jsons(project)
    assert report_jsons(again) == files
    assert {"reports/metrics.json", "reports/details.json", "reports/localization.json"} <= set(files)
    assert sum(f.startswith("reports/stages/") for f in files) >= 15, files
    first = without_timings({f: json.loads((project / f).read_text()) for f in files})
    second = without_timings({f: json.loads((again / f).read_text()) for f in files})
    headline = first["reports/metrics.json"]
    assert headline["localization"] and headline["navigation"] and headline["recon"]
    # Exact: with MKL's default dispatch the encoder's float results changed when the CPU was loaded (rnr sets
    # MKL_CBWR=AUTO, rnr/__init__.py), and the first MKL vector-math call of a process raced between two threads
    # (rnr/determinism.py warms it up on one thread).  Before those fixes runs differed at 1e-8 to 1e-7 relative;
    # after them three pairs of whole smoke runs, each with one run under load, agreed in all 77 metrics (then
    # all of metrics.json; now metrics.json holds the headline, and every stage JSON of reports/ is compared too).
    a, b = _flat(first), _flat(second)
    assert a.keys() == b.keys(), sorted(set(a) ^ set(b))
    differ = {k: (v, b[k]) for k, v in a.items() if not _same(v, b[k])}
    assert not differ, differ


def _same(x, y) -> bool:
    """Equal, with NaN equal to NaN (a method that never localizes has NaN errors in both runs)."""
    if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
        return True
    return x == y


def _flat(metrics, prefix=""):
    """``{"a.b[0].c": value}`` of nested dicts and lists (a list's items by index)."""
    out = {}
    items = metrics.items() if isinstance(metrics, dict) else ((f"[{i}]", v) for i, v in enumerate(metrics))
    for k, v in items:
        key = f"{prefix}{k}" if str(k).startswith("[") or not prefix else f"{prefix}.{k}"
        if isinstance(v, (dict, list)) and v:
            out.update(_flat(v, key))
        else:
            out[key] = v
    return out
