"""The Global Planner (GP): traversability probability maps from UAV orthophotos, and candidate scoring.

A small U-Net (`TraversabilityUNet`) maps an orthophoto, resampled to the model's ground resolution
(`GlobalPlannerConfig.resolution_m`, 0.2 m/px; OpenDroneMap orthophotos at 3 cm or 0.5 m satellite maps are
resampled to it), to the probability that the robot's centre can be at each pixel; probabilities are resampled
back to the input grid. Its path head samples the decoder features (and the map's logit) at a candidate's
waypoints, joins them with the normalised robot-frame waypoint coordinates and maps them through an MLP to one
probability for the whole candidate. `score_candidates` scores the Local Planner's candidates on a map with the
paper's Score(a_k) = sum_i P_m(x_i, y_i) P_w(x_i, y_i) (pure numpy; formula in its docstring).

Labels come from trajectory data only (positive-unlabelled learning), so a real robot's log plus an orthophoto
trains it the same way:
- positives: pixels within `positive_radius_m` (the robot radius) of the robot's positions, densified between
  frames (steps over 3 m, localisation jumps, are not filled in);
- negatives: pixels within `negative_radius_m` of each bump event's contact point (`events` with contact_x/y in
  the side file: collisions and blocked attempts that the collector records; contact points are in local metres,
  so they are used where the side file has its geo_frame); a contact wins over a footprint;
- everything else is unlabelled. The map is trained as positive-unlabelled data with the non-negative PU risk
  (Kiryo et al. 2017): pi E_P[L+] + max(0, E_M[L-] - pi E_P[L-]) + E_N[L-], with P the footprint pixels, M all
  valid pixels of the crops (a sample of the map), N the contacts, and the class prior pi = `class_prior` (0.95:
  the share of a park assumed drivable). Ground that looks like where robots drove is not pushed down; what looks
  unlike it (water, fenced works, trunks, the fenced park border next to the map's no-data edge, which training
  crops reach past by `edge_margin_px`, with a valid-data mask as the 4th input channel) carries the negative risk.
  Assumptions: footprints are a fair sample of drivable looks (paths are over-represented, so rarely driven
  drivable ground such as under tree canopies may come out lower than the ground truth; the project's collector
  therefore also passes close beside objects and under canopies), bumps reach every kind of blocked ground (the
  collector aims half of them at blocked ground rather than objects), and pi is about right. Because contacts are
  rare, `on_contact_crop_fraction` of the training crops are centred on one.
- path-head labels: real future segments (N waypoints every `waypoint_stride` frames) are positive, except those
  that lead into a bump, which are negative, as are straight candidates from the poses before a bump to its
  contact point; each real segment also gets a synthetic twin, the shape of another real segment proposed at its
  pose (so shape alone tells nothing), negative when it reaches a negative pixel or leaves the map, positive when
  every waypoint lies on driven ground, unlabelled otherwise; the path head uses per-class mean focal losses with
  the unlabelled weighted by `unlabelled_weight` as weak negatives.
The loss is the paper's focal loss, L = -lambda (1-p)^gamma log p for positives and -lambda p^gamma log(1-p) for
negatives, lambda = 3 and gamma = 2 in the config.

Assumptions: the robot is well localised on the map. Positions are placed through the side file's `geo_frame`
(park-local metres -> UTM, exact in simulation); without it, through its GPS fixes and the raster's CRS (a real
robot), with yaw taken as counter-clockwise from east. The map shows the ground as it was when the data were
recorded. The simulator's ground-truth traversability raster is never used here; only `kiterunner gp eval` and the
benchmark compare against it.
"""

from pathlib import Path

from kiterunner.global_planner.config import GlobalPlannerConfig, ScoreConfig
from kiterunner.global_planner.inference import overlay_png, predict_array, predict_geotiff
from kiterunner.global_planner.model import CheckpointError, TraversabilityUNet, focal_loss
from kiterunner.global_planner.scoring import ProbabilityMap, score_candidates, waypoint_weights

__all__ = [
    "GlobalPlannerConfig", "ScoreConfig", "TraversabilityUNet", "CheckpointError", "focal_loss", "predict_array",
    "predict_geotiff", "overlay_png", "ProbabilityMap", "score_candidates", "waypoint_weights",
    "default_weights", "load_planner",
]


def default_weights() -> Path:
    """Folder of the shipped checkpoint."""
    from kiterunner.outputs import shipped_weights

    return shipped_weights("global_planner")


def load_planner(checkpoint: str | None = None) -> tuple[TraversabilityUNet, dict]:
    """(model in eval mode, input stats) of a checkpoint folder; the shipped one by default."""
    return TraversabilityUNet.from_pretrained(checkpoint or default_weights())
