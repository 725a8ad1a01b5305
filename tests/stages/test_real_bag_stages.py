"""The two stages of the real robot log as dvc.yaml runs them: ``record_real_bag`` writes the bag and its metrics,
``replay_real_bag`` reads the bag and the model files and writes ``reports/real_bag.json`` and the figure; a bag
that is not there is one clear error line (untrained tiny models: the plumbing, not accuracy)."""

from __future__ import annotations

import json
import subprocess
import sys

import torch
import yaml

from rnr.config import from_dict
from rnr.localization.net import LocalizationNet, save_localizer
from rnr.model import RNRMapModel, Variant, model_path, save_model
from stages import record_real_bag, replay_real_bag
from tests.conftest import REPO
from tests.real_bag_config import SCENE, tiny_bag_config

TINY = tiny_bag_config(32, 24, 0.75)


def test_record_then_replay_writes_the_bag_the_metrics_and_the_figure(tmp_path):
    cfg = from_dict(TINY)
    summary = record_real_bag.main(cfg, SCENE, tmp_path / "bag", tmp_path / "record.json")
    assert summary.startswith("hololens_office: 24 frames") and "jpeg colour 540x360" in summary
    assert "16UC1 depth 270x180" in summary
    run = json.loads((tmp_path / "record.json").read_text())
    assert run["frames"] == 24 and run["bag_bytes"] > 0 and (tmp_path / "bag" / "metadata.yaml").is_file()
    torch.manual_seed(0)
    for variant in (Variant(False, False), Variant(True, True)):
        save_model(model_path(variant, tmp_path / "ae"), RNRMapModel(cfg.model, variant), variant, cfg.model)
    for key, variant, rotation in (("rnr_map", Variant(False, False), "plain"),
                                   ("proposed", Variant(True, True), "weighted")):
        net = LocalizationNet(cfg.localizer, 4, rotation)
        save_localizer(tmp_path / "loc" / f"{key}.pt", net, key, variant, cfg.localizer)
    line = replay_real_bag.main(cfg, tmp_path / "bag", tmp_path / "ae", tmp_path / "loc", tmp_path / "real_bag.json",
                                tmp_path / "real_bag.png")
    assert line.startswith("24 frames (18 mapping, 2 in the maps, 6 localized)")
    out = json.loads((tmp_path / "real_bag.json").read_text())
    assert set(out["real_bag"]) == {"rnr_map", "rnr_map_pf", "rnr_map_pp", "rnr_map_pp_pf"}
    assert out["seconds"] > 0 and out["inference"]["dtype"] == "float32"
    assert (tmp_path / "real_bag.png").stat().st_size > 0


def test_a_missing_bag_is_one_error_line_naming_it(tmp_path):
    (tmp_path / "params.yaml").write_text(yaml.safe_dump({"data_seed": 0}))
    result = subprocess.run([sys.executable, "-m", "stages.replay_real_bag", "--bag", "nothing", "--autoencoders",
                             "ae", "--localizers", "loc", "--out", "o.json", "--figure", "f.png"], cwd=tmp_path,
                            env={"PYTHONPATH": str(REPO), "PATH": ""}, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith("replay_real_bag: error: nothing: no such bag")
    assert not (tmp_path / "o.json").exists()
