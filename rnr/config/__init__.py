"""Strict, typed configuration of the pipeline (one dataclass per ``params.yaml`` section).

Every field carries a one-line doc (``param(..., doc=...)``) and optional range checks.  Sections are
grouped by domain and lifecycle, one module each: :mod:`~rnr.config.data`, :mod:`~rnr.config.model`,
:mod:`~rnr.config.training`, :mod:`~rnr.config.evaluation` (evaluation-only keys, which no training stage
depends on), :mod:`~rnr.config.localization`, :mod:`~rnr.config.navigation`, :mod:`~rnr.config.runtime`;
:mod:`~rnr.config.root` is the whole file and :mod:`~rnr.config.loader` reads it strictly::

    python -m rnr.config apply configs/smoke.yaml          # rewrites params.yaml in place
    python -m rnr.config check                              # validates params.yaml
    python -m rnr.config show                               # every key of params.yaml with its doc

so that DVC hashes the parameters the stages really read.
"""

from rnr.config.cli import main
from rnr.config.data import DataConfig, RealSceneConfig, ResizeConfig, SplitConfig, SyntheticConfig
from rnr.config.evaluation import EvalLocalizationConfig, EvalRealConfig, EvalReconConfig
from rnr.config.fields import ConfigError, param, section
from rnr.config.loader import (
    PARAMS_FILE,
    apply_overlay,
    deep_merge,
    describe,
    differing_keys,
    from_dict,
    load_params,
    params_with_overlay,
    section_from_dict,
    to_dict,
)
from rnr.config.localization import LocalizerConfig, LocNerfConfig, OptimConfig, ParticleFilterConfig
from rnr.config.model import EncoderConfig, InferenceConfig, MapConfig, ModelConfig, RendererConfig
from rnr.config.navigation import BagsConfig, NavigationConfig
from rnr.config.real_bag import RealBagConfig, RealBagRecordConfig, RealBagReplayConfig
from rnr.config.root import Config
from rnr.config.runtime import BenchConfig, RuntimeConfig
from rnr.config.training import PhotometricConfig, TrainAutoencoderConfig, TrainLocalizerConfig

__all__ = [
    "PARAMS_FILE", "BagsConfig", "BenchConfig", "Config", "ConfigError", "DataConfig", "EncoderConfig",
    "EvalLocalizationConfig", "EvalRealConfig", "EvalReconConfig", "InferenceConfig", "LocNerfConfig",
    "LocalizerConfig", "MapConfig", "ModelConfig", "NavigationConfig", "OptimConfig", "ParticleFilterConfig",
    "PhotometricConfig", "RealBagConfig", "RealBagRecordConfig", "RealBagReplayConfig", "RealSceneConfig",
    "RendererConfig", "ResizeConfig", "RuntimeConfig", "SplitConfig", "SyntheticConfig",
    "TrainAutoencoderConfig", "TrainLocalizerConfig", "apply_overlay", "deep_merge", "describe", "differing_keys",
    "from_dict", "load_params", "main", "param", "params_with_overlay", "section", "section_from_dict", "to_dict",
]
