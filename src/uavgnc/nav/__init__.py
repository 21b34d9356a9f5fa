"""Navigation (layer 2): localization filters, EKF-SLAM, AMCL, mapping and target tracking (thesis §4.2.2,
§4.3.2, §4.4.2, §5.1.2, §5.2.5).

Imports ``uavgnc.core`` and ``uavgnc.perception`` only (and the OctoMap library). Every filter is a small pure
class: messages in, ``predict``/``update_*`` calls, estimates out; no clock, no I/O beyond ``logging`` of
rejected input.
"""

from uavgnc.nav.altimeter_bias import AltimeterBiasFilter, AltimeterBiasParams
from uavgnc.nav.amcl import Amcl, AmclParams
from uavgnc.nav.ekf_slam import EkfSlam, EkfSlamParams
from uavgnc.nav.elevation import ElevationGrid, elevation_from_octomap, elevation_from_points
from uavgnc.nav.gating import GateResult, chi2_threshold
from uavgnc.nav.hybrid_localization import HybridLocalizer, HybridLocalizerParams
from uavgnc.nav.likelihood_field import LikelihoodField, OccupancyMap2D
from uavgnc.nav.mapping import OctoMapParams, OctoMapper
from uavgnc.nav.marker_localization import Box, MarkerLocalizer, MarkerLocalizerParams
from uavgnc.nav.scan import ScanParams
from uavgnc.nav.target_tracking import TargetTracker, TargetTrackerParams
from uavgnc.nav.voxel_scoring import voxel_scores

__all__ = [
    "AltimeterBiasFilter",
    "AltimeterBiasParams",
    "Amcl",
    "AmclParams",
    "Box",
    "EkfSlam",
    "EkfSlamParams",
    "ElevationGrid",
    "GateResult",
    "HybridLocalizer",
    "HybridLocalizerParams",
    "LikelihoodField",
    "MarkerLocalizer",
    "MarkerLocalizerParams",
    "OccupancyMap2D",
    "OctoMapParams",
    "OctoMapper",
    "ScanParams",
    "TargetTracker",
    "TargetTrackerParams",
    "chi2_threshold",
    "elevation_from_octomap",
    "elevation_from_points",
    "voxel_scores",
]
