"""The whole ``params.yaml``: one field per section, and the checks that span sections."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rnr.config.data import DataConfig, ResizeConfig, SyntheticConfig
from rnr.config.evaluation import EvalLocalizationConfig, EvalRealConfig, EvalReconConfig
from rnr.config.fields import ConfigError, param, section
from rnr.config.localization import LocalizerConfig, LocNerfConfig, OptimConfig, ParticleFilterConfig
from rnr.config.model import InferenceConfig, ModelConfig
from rnr.config.navigation import BagsConfig, NavigationConfig
from rnr.config.real_bag import RealBagConfig
from rnr.config.runtime import BenchConfig, RuntimeConfig
from rnr.config.training import TrainAutoencoderConfig, TrainLocalizerConfig


@dataclass
class Config:
    """The whole ``params.yaml``."""

    data_seed: int = param(0, "seed of the data: scene generation, scene draws, the navigation environments and the evaluation protocol's noise", ge=0, le=2**32 - 1)
    train_seed: int = param(0, "seed of training: initial weights and the draws of clips, rays and queries (a seed study varies this alone)", ge=0, le=2**32 - 1)
    weight: bool = param(True, "proposed model uses the weighted map (softmax pixel weights, eq. 6)")
    pe: bool = param(True, "proposed model uses the positional encoding of pixel positions (eq. 5)")
    device: Literal["auto", "cpu", "cuda"] = param("auto", "auto: a GPU when one is present, else the CPU")
    data: DataConfig = section(DataConfig, "scene selection")
    synthetic: SyntheticConfig = section(SyntheticConfig, "embedded synthetic scenes")
    resize: ResizeConfig = section(ResizeConfig, "resize stage")
    model: ModelConfig = section(ModelConfig, "RNR-Map++ model sizes")
    train_autoencoder: TrainAutoencoderConfig = section(TrainAutoencoderConfig, "autoencoder training")
    eval_recon: EvalReconConfig = section(EvalReconConfig, "reconstruction evaluation")
    localizer: LocalizerConfig = section(LocalizerConfig, "correlation localizer architecture")
    train_localizer: TrainLocalizerConfig = section(TrainLocalizerConfig, "localizer training")
    eval_localization: EvalLocalizationConfig = section(EvalLocalizationConfig, "Table II's evaluation protocol")
    eval_real: EvalRealConfig = section(EvalRealConfig, "Tables I and II on the real scenes (data.real)")
    particle_filter: ParticleFilterConfig = section(ParticleFilterConfig, "particle filter")
    loc_nerf: LocNerfConfig = section(LocNerfConfig, "Loc-NeRF baseline")
    optim: OptimConfig = section(OptimConfig, "optimisation-based tracking baseline")
    navigation: NavigationConfig = section(NavigationConfig, "RNR-Nav simulation")
    bags: BagsConfig = section(BagsConfig, "ROS 2 bag topics")
    real_bag: RealBagConfig = section(RealBagConfig, "a real scene as a robot's ROS 2 bag, and its replay")
    inference: InferenceConfig = section(InferenceConfig, "inference precision of the trained encoders")
    bench: BenchConfig = section(BenchConfig, "benchmarks")
    runtime: RuntimeConfig = section(RuntimeConfig, "execution settings that do not change results")

    def __post_init__(self) -> None:
        s = self.synthetic
        if s.min_rooms > s.max_rooms:
            raise ConfigError(f"synthetic.min_rooms ({s.min_rooms}) exceeds synthetic.max_rooms ({s.max_rooms})")
        if s.camera_height_min > s.camera_height_max:
            raise ConfigError("synthetic.camera_height_min exceeds synthetic.camera_height_max")
        if s.robot_camera_height_min > s.robot_camera_height_max:
            raise ConfigError("synthetic.robot_camera_height_min exceeds synthetic.robot_camera_height_max")
        n = self.navigation
        if n.occupancy.obstacle_max_height < n.robot.robot_height:
            raise ConfigError(f"navigation.occupancy.obstacle_max_height ({n.occupancy.obstacle_max_height}) is below "
                              f"navigation.robot.robot_height "
                              f"({n.robot.robot_height}): the occupancy map would miss obstacles the robot hits")
        t = self.train_autoencoder
        if t.context_every >= t.clip_frames:
            raise ConfigError("train_autoencoder.context_every must be below train_autoencoder.clip_frames "
                              "(a clip needs unseen frames)")
        r = self.model.renderer
        if r.near >= r.far:
            raise ConfigError(f"model.renderer.near ({r.near}) must be below model.renderer.far ({r.far})")
        e = self.model.encoder
        if e.pe_free_dim >= e.latent_dim:
            raise ConfigError(f"model.encoder.pe_free_dim ({e.pe_free_dim}) must be below model.encoder.latent_dim "
                              f"({e.latent_dim}): the PE tower needs at least one latent channel")
        m = self.model.map
        if m.height_min >= m.height_max:
            raise ConfigError("model.map.height_min must be below model.map.height_max")
        for name in ("train", "test"):
            check_split_sources(self.data, name)
        check_real_scenes(self.data)


def check_split_sources(data: DataConfig, name: str) -> None:
    """``data.<name>``: each source's scene count or names and root; a list of sources (``data.train``) holds at
    least one, at most one synthetic (its scenes are named by split and index), and no ScanNet-layout scene twice."""
    split = getattr(data, name)
    sources = data.sources(name)
    if isinstance(split, list) and not sources:
        raise ConfigError(f"data.{name}: the list of training sources is empty")
    for k, source in enumerate(sources):
        key = f"data.{name}[{k}]" if isinstance(split, list) else f"data.{name}"
        if isinstance(source.scenes, int) and source.scenes < 1:
            raise ConfigError(f"{key}.scenes must be at least 1, got {source.scenes}")
        if isinstance(source.scenes, list):
            if source.source == "synthetic":
                raise ConfigError(f"{key}.scenes: a list of names needs source: scannet; synthetic takes a count")
            if not source.scenes:
                raise ConfigError(f"{key}.scenes: the list of scene names is empty")
        if source.source == "scannet" and not source.root:
            raise ConfigError(f"{key}.root must name a ScanNet folder when {key}.source is scannet")
    if sum(s.source == "synthetic" for s in sources) > 1:
        raise ConfigError(f"data.{name}: more than one synthetic source; give one with the total count")
    listed = data.listed_scenes(name)
    twice = sorted({n for n in listed if listed.count(n) > 1})
    if twice:
        raise ConfigError(f"data.{name}: scene(s) {', '.join(twice)} listed by more than one source")


def check_real_scenes(data: DataConfig) -> None:
    """``data.real``: at least one scene, unique names, each with a root and a name, and none of the training
    scenes named in ``data.train.scenes`` (real scenes are test scenes only; a drawn count is checked against the
    prepared manifest by ``eval_real``)."""
    if not data.real:
        raise ConfigError("data.real: list at least one real RGB-D scene ({root, scene}; the shared fixtures by "
                          "default)")
    for i, real in enumerate(data.real):
        if not real.root or not real.scene:
            raise ConfigError(f"data.real[{i}]: both root and scene must be given, got root {real.root!r}, "
                              f"scene {real.scene!r}")
    names = [real.scene for real in data.real]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"data.real: scene name(s) {', '.join(twice)} listed more than once")
    listed = set(data.listed_scenes("train"))
    clash = [n for n in names if n in listed]
    if clash:
        raise ConfigError(f"data.real: {', '.join(clash)} is also in data.train.scenes; a real scene is a test "
                          f"scene only, never train on it")
