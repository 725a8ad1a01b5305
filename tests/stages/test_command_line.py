"""Every stage script prints its usage for ``--help`` and runs nothing; a wrong argument is a usage error."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tests.conftest import REPO

STAGES = sorted(p.stem for p in (REPO / "stages").glob("*.py") if not p.stem.startswith("_"))


def run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_every_dvc_stage_has_a_script():
    cmds = [s.get("cmd") or s["do"]["cmd"] for s in yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"].values()]
    assert {c.split()[2].removeprefix("stages.") for c in cmds} == set(STAGES)


@pytest.mark.parametrize("stage", STAGES)
def test_help_prints_the_usage_and_writes_nothing(stage, tmp_path):
    (tmp_path / "params.yaml").write_text("data_seed: 0\n")
    before = sorted(tmp_path.rglob("*"))
    result = run([f"stages.{stage}", "--help"], tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"usage: python -m stages.{stage}"), result.stdout
    assert "dvc repro" in result.stdout
    assert sorted(tmp_path.rglob("*")) == before


@pytest.mark.parametrize("args, message", [
    (["stages.build_maps", "true"], "the following arguments are required: pe"),
    (["stages.eval_recon", "true", "maybe"], "expected true or false, got 'maybe'"),
    (["stages.train_localizer", "loc_nerf"], "invalid choice: 'loc_nerf'"),
    (["stages.prepare_data", "--out", "o", "--metrics", "m.json", "extra"], "unrecognized arguments: extra"),
    (["stages.prepare_data"], "the following arguments are required: --out, --metrics"),
])
def test_a_wrong_argument_is_a_usage_error_before_anything_runs(args, message, tmp_path):
    result = run(args, tmp_path)
    assert result.returncode == 2 and message in result.stderr, result.stderr
    assert list(tmp_path.iterdir()) == []
