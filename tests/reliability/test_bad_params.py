"""Bad params as a user or a bad ``-S`` writes them: the first stage, check_params, stops with the key named."""

import json

import pytest

from tests.reliability.tiny_project import run_stage


@pytest.mark.parametrize("params, message", [
    ("weight: maybe\n", "weight: expected true or false, got str 'maybe'"),
    ("train_autoencoder:\n", "train_autoencoder: the section is empty (null)"),
    ("train_autoencoder:\n  lr: 1e9\n", "train_autoencoder.lr: 1000000000.0 is out of range (must be <= 1)"),
    ("train_seed: 1e20\n", "train_seed: expected an integer, got float"),
    ("data_seed: 100000000000000000000\n", "data_seed: 100000000000000000000 is out of range"),
    ("seed: 0\n", "unknown key(s) seed"),
    ("localization:\n  steps: 10\n", "unknown key(s) localization"),
    ("navigation:\n  stop_m: 0.2\n", "unknown key(s) navigation.stop_m"),
])
def test_check_params_names_the_bad_key_and_writes_nothing(params, message, tmp_path):
    (tmp_path / "params.yaml").write_text(params)
    result = run_stage(tmp_path, "check_params")
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stderr.startswith("check_params: error: params.yaml: ") and message in result.stderr, result.stderr
    assert not (tmp_path / "reports").exists()


def test_a_valid_change_leaves_the_check_output_byte_identical(tmp_path):
    """The output holds no params, so a valid edit re-runs nothing downstream through it."""
    outputs = []
    for params in ("weight: true\n", "weight: false\neval_localization:\n  success_m: 0.25\n"):
        (tmp_path / "params.yaml").write_text(params)
        result = run_stage(tmp_path, "check_params")
        assert result.returncode == 0, result.stderr
        outputs.append((tmp_path / "reports/stages/check_params.json").read_bytes())
    assert outputs[0] == outputs[1] and json.loads(outputs[0])["valid"] is True
