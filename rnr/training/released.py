"""Released autoencoder weights: a trained model committed under ``released/autoencoder/`` with its provenance.

A model that needs more CPU hours than a default ``dvc repro`` may take is trained once (with a long-run profile,
resumable from a committed checkpoint: ``scripts/release_autoencoder.py``) and committed as

* ``<weight>_<pe>.pt``: the model file exactly as :func:`rnr.model.save_model` writes it;
* ``<weight>_<pe>.json``: its provenance: the profile, steps, training seed, the sha256 of the training split it
  saw, the commit, the wall time, the params it was trained with, its loss history and the file's sha256.

``train_autoencoder.init: released`` makes the ``train_autoencoder`` stage install that file instead of training
(``scratch``, the training itself). The release is refused, with a message naming the file and the keys, when its
params differ from the run's (``params.yaml`` must say how the model was made, so ``-S train_autoencoder.init=scratch``
reproduces it), when its file does not match its recorded sha256, or when its weights do not fit the model
(:func:`rnr.model.load_model`: variant, configuration, shapes).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import torch

from rnr.config import Config, ConfigError
from rnr.config.loader import differing_keys, to_dict
from rnr.data.store import load_split
from rnr.errors import DataError
from rnr.io.atomic import atomic_write_bytes, atomic_write_json
from rnr.model import Variant, load_model
from rnr.training.autoencoder import checkpoint_config, train_autoencoder
from rnr.training.checkpoint import save_checkpoint

RELEASE_DIR = Path("released/autoencoder")
"""Where the default pipeline's released autoencoders live (relative to the repository root)."""

UNCOMPARED_TRAINING_KEYS = ("init", "checkpoint_every", "diagnostics")
"""``train_autoencoder`` keys that do not change the trained weights (how often to checkpoint, extra measurements,
and ``init`` itself), so a release is not refused for them."""


def release_paths(directory: Path, variant: Variant) -> tuple[Path, Path]:
    """(model file, provenance file) of ``variant`` in ``directory``."""
    return directory / f"{variant.tag}.pt", directory / f"{variant.tag}.json"


def release_params(cfg: Config) -> dict[str, Any]:
    """The params that decide a trained autoencoder's weights (what a release records and is checked against)."""
    train = {k: v for k, v in to_dict(cfg.train_autoencoder).items() if k not in UNCOMPARED_TRAINING_KEYS}
    data = to_dict(cfg.data)
    return {"data_seed": cfg.data_seed, "train_seed": cfg.train_seed, "model": to_dict(cfg.model),
            "train_autoencoder": train, "data": {"train": data["train"]}, "synthetic": to_dict(cfg.synthetic)}


def file_sha256(path: Path) -> str:
    """sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def split_sha256(resized: Path, split: str = "train") -> str:
    """sha256 over a resized split's scene files (their names and bytes, in ``index.json`` order): which data a
    model was trained on."""
    try:
        scenes = json.loads((resized / "index.json").read_text())["splits"][split]["scenes"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise DataError(f"{resized / 'index.json'}: cannot list the {split} split's scenes ({err!r})") from None
    h = hashlib.sha256()
    for scene in scenes:
        path = resized / split / scene["file"]
        if not path.is_file():
            raise DataError(f"{path}: listed in {resized / 'index.json'} but missing")
        h.update(f"{path.name}|{file_sha256(path)}|".encode())
    return h.hexdigest()


def git_commit(repo: Path = Path(".")) -> str:
    """The checked-out commit (``+dirty`` when tracked files differ from it), or ``unknown`` outside git."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=repo,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return sha + ("+dirty" if dirty else "")


def write_release(directory: Path, variant: Variant, cfg: Config, model_file: Path, summary: dict[str, Any],
                  profile: str, resized: Path) -> Path:
    """Copy a trained ``model_file`` into ``directory`` with its provenance; returns the provenance file.

    ``summary`` is :func:`rnr.training.autoencoder.train_autoencoder`'s (with its ``history``); ``profile`` names
    the params profile the model was trained with (e.g. ``configs/long.yaml``)."""
    pt, meta = release_paths(directory, variant)
    data = model_file.read_bytes()
    atomic_write_bytes(pt, data)
    history = [{k: round(float(v), 6) for k, v in h.items()} for h in summary.get("history", [])]
    record = {
        "variant": variant.tag, "profile": profile, "steps": summary["steps"], "train_seed": cfg.train_seed,
        "data": {"path": str(resized / "train"), "sha256": split_sha256(resized)},
        "commit": git_commit(), "seconds": summary.get("seconds"),
        "created": dt.datetime.now(dt.timezone.utc).replace(microsecond=0).isoformat(),
        "model_sha256": hashlib.sha256(data).hexdigest(),
        "params": release_params(cfg),
        "summary": {k: v for k, v in summary.items() if k != "history"},
        "history": history,
    }
    atomic_write_json(meta, record)
    return meta


def read_release(directory: Path, variant: Variant, cfg: Config) -> dict[str, Any]:
    """The provenance of ``variant``'s release in ``directory``, after checking it against ``cfg`` (see module)."""
    pt, meta = release_paths(directory, variant)
    for path in (pt, meta):
        if not path.is_file():
            raise DataError(f"{path}: no released {variant.tag} autoencoder here (train_autoencoder.init = released); "
                            "train one with -S train_autoencoder.init=scratch, or release one with "
                            "scripts/release_autoencoder.py")
    try:
        record = json.loads(meta.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DataError(f"{meta}: not readable JSON ({err})") from None
    if not isinstance(record, dict) or not isinstance(record.get("params"), dict):
        raise DataError(f"{meta}: not a release provenance file (no params)")
    if record.get("variant") != variant.tag:
        raise DataError(f"{meta}: provenance of variant {record.get('variant')}, expected {variant.tag}")
    if not isinstance(record.get("summary"), dict) or "steps" not in record["summary"]:
        raise DataError(f"{meta}: no training summary recorded")
    if file_sha256(pt) != record.get("model_sha256"):
        raise DataError(f"{pt}: its sha256 does not match the one {meta} records (a damaged or replaced file)")
    ours = release_params(cfg)
    keys = differing_keys(record["params"], ours)
    if keys:
        shown = "; ".join(f"{k}: {_value(record['params'], k)!r} in {meta}, {_value(ours, k)!r} in this run's params"
                          for k in keys[:6])
        raise ConfigError(f"{pt} was trained with other params than this run's ({shown}"
                          f"{'; ...' if len(keys) > 6 else ''}): set them as the release has them, or train with "
                          "-S train_autoencoder.init=scratch")
    try:
        load_model(pt, cfg.model, variant)  # variant, configuration, shapes and integrity of the weights
    except (DataError, RuntimeError) as err:
        raise DataError(f"{pt}: released weights that do not fit this model ({err})") from None
    return record


def _value(tree: Any, dotted: str) -> Any:
    for key in dotted.split("."):
        if not isinstance(tree, dict) or key not in tree:
            return "(absent)"
        tree = tree[key]
    return tree


def install_release(directory: Path, variant: Variant, cfg: Config, model_out: Path, checkpoint: Path,
                    resized: Path | None = None) -> dict[str, Any]:
    """Check ``variant``'s release against ``cfg`` and copy it to ``model_out``; returns the stage's summary
    (the release's training summary and history, ``init: released`` and its provenance). With ``resized`` the
    summary also says whether this run's training split is the one the release was trained on (``data_matches``:
    on another CPU type the generated scenes may differ in the last bits, so a mismatch is reported, not refused).

    ``checkpoint`` (the training stage's persisted checkpoint): left as it is when it exists (a scratch run's
    progress); otherwise it records the installed weights under ``init: released``, a configuration a scratch run
    never resumes from (it starts afresh, as ``-S train_autoencoder.init=scratch`` promises)."""
    record = read_release(directory, variant, cfg)  # every check before anything is written
    pt, _ = release_paths(directory, variant)
    atomic_write_bytes(model_out, pt.read_bytes())
    if not checkpoint.exists():
        model = load_model(pt, cfg.model, variant)
        optimizer = torch.optim.Adam(model.parameters())
        save_checkpoint(checkpoint, int(record.get("steps", 0)), {"model": model}, optimizer, [],
                        checkpoint_config(cfg, variant))
    summary = {**record["summary"], "history": record.get("history", [])}
    summary["init"] = "released"
    summary["release"] = {k: record.get(k) for k in ("profile", "steps", "train_seed", "commit", "seconds", "created",
                                                     "model_sha256")}
    summary["release"]["file"] = str(pt)
    summary["release"]["data_sha256"] = record.get("data", {}).get("sha256")
    if resized is not None:
        summary["release"]["data_matches"] = split_sha256(resized) == summary["release"]["data_sha256"]
    return summary


def sessions_path(checkpoint: Path) -> Path:
    """``<checkpoint>.sessions.json``: one entry per training session of a long run (its steps and wall time)."""
    return Path(f"{checkpoint}.sessions.json")


def train_release(cfg: Config, variant: Variant, resized: Path, checkpoint: Path, out_dir: Path, profile: str,
                  steps_now: int | None = None) -> dict[str, Any]:
    """Train (or go on training) ``variant`` from ``checkpoint`` for at most ``steps_now`` steps; once it reaches
    ``cfg.train_autoencoder.steps`` release it into ``out_dir``. Returns ``{"step", "steps", "released"}``.

    Every session appends its steps, wall time and commit to :func:`sessions_path`, so the release's ``seconds``
    is the whole run's training time, however many sessions it took."""
    scenes = load_split(resized, "train", cfg.runtime.scene_cache)
    log = sessions_path(checkpoint)
    sessions = json.loads(log.read_text()) if log.is_file() else []
    before = sessions[-1]["to_step"] if sessions else 0
    with tempfile.TemporaryDirectory() as tmp:
        model_tmp = Path(tmp) / f"{variant.tag}.pt"
        summary = train_autoencoder(cfg, variant, scenes, model_tmp, checkpoint, stop_after=steps_now)
        step = summary["steps"]
        if step > before:
            sessions.append({"from_step": before, "to_step": step, "seconds": summary["seconds"],
                             "commit": git_commit(), "profile": profile,
                             "ended": dt.datetime.now(dt.timezone.utc).replace(microsecond=0).isoformat()})
            atomic_write_json(log, sessions)
        done = step >= cfg.train_autoencoder.steps and model_tmp.is_file()
        if done:
            summary["seconds"] = round(sum(s["seconds"] for s in sessions), 1)
            summary["sessions"] = len(sessions)
            write_release(out_dir, variant, cfg, model_tmp, summary, profile, resized)
    return {"step": step, "steps": cfg.train_autoencoder.steps, "released": done}
