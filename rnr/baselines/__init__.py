"""Baselines behind the same ``Localizer`` interface: Loc-NeRF and RNR-Map's optimisation-based tracking."""

from rnr.baselines.loc_nerf import LocNerf, free_space_mask
from rnr.baselines.optim_tracking import OptimTracking
from rnr.baselines.render_map import RenderMap

__all__ = ["LocNerf", "OptimTracking", "RenderMap", "free_space_mask"]
