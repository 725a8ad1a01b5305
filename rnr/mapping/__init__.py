"""RNR-Map++ mapping: positional encoding gamma (eq. 5), the encoder, pixel weights beta (eq. 6),
registration F_reg (eqs. 1-4, 6-7) and global map fusion (M = S / N)."""

from rnr.mapping.encoder import MapEncoder
from rnr.mapping.fusion import GlobalMap, MapConfigError, weighted_map
from rnr.mapping.height_share import height_features, height_r2
from rnr.mapping.positional import gamma, gamma_channels_first, pixel_position_encoding, position_channels
from rnr.mapping.registration import (
    LocalMaps,
    MapGrid,
    backproject_frames,
    grid_for_scene,
    register,
    register_frames,
    register_reference,
    registration_cells,
    registration_mask,
)
from rnr.mapping.weights import logit_spread, mean_spread, pixel_weights

__all__ = [
    "GlobalMap", "LocalMaps", "MapConfigError", "MapEncoder", "MapGrid", "backproject_frames", "gamma",
    "gamma_channels_first", "grid_for_scene", "height_features", "height_r2", "logit_spread", "mean_spread",
    "pixel_position_encoding", "pixel_weights", "position_channels", "register", "register_frames",
    "register_reference", "registration_cells", "registration_mask", "weighted_map",
]
