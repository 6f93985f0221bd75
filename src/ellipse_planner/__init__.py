"""ellipse_planner: path planning among moving elliptical obstacles with bounded uncertainty.

A workbook reproducing and extending G.K. Singh and A. Gopal, "Path Planning in the Presence
of Dynamically Moving Obstacles with Uncertainty".  This module only re-exports the public
names of the core.

The core is the flat set of modules here, in the paper's order: ``geometry`` (§3.1),
``scenario`` (and ``gallery``, seeded scenarios beyond the paper's), ``paths`` (§2, §4),
``safe_sets``, ``objective`` (§4), ``certify``, ``ga`` and ``minimizers``, ``planner``,
``robustness`` (§4.1), ``uncertainty`` (models of bounds that change with time), ``tracks``
(recorded pedestrians, ETH and UCY), ``prediction`` (their constant-velocity Kalman
prediction as obstacles) and ``crowd`` (the closed loop through a recorded crowd),
``sweep`` (parameter sweeps on any executor), ``cli``; ``checks`` holds the argument checks
they share.
``ellipse_planner.studies`` holds what the notebooks compute and ``ellipse_planner.viz`` every
figure, slider panel and table; the core imports neither.
"""

from . import ga
from .certify import Certificate, certify, certify_best
from .crowd import CROWD_PLANNERS, CrowdResult, Episode, episodes, simulate_crowd
from .gallery import GALLERY, gallery_scenario, register_gallery_scenario, scenario_from_spec
from .geometry import (
    AreaEstimate,
    Conservativeness,
    conservativeness,
    ellipse_extent,
    ellipse_points,
    ellipse_signed_distance,
    in_uncertain_set,
    sample_admissible,
    uncertain_box,
    uncertain_set_area,
    uncertain_set_radius,
    world_aabb,
)
from .minimizers import MINIMIZERS, de_minimize, get_minimizer, register_minimizer
from .objective import Objective
from .paths import (
    PATH_FAMILIES,
    BSplinePath,
    PathFamily,
    SplinePath,
    bspline_path,
    get_path,
    paper_path,
    register_path_family,
    resolve_path,
    time_grid,
)
from .planner import plan
from .prediction import (
    BODY_SEMI_AXES,
    Calibration,
    FilterState,
    NoiseFit,
    Prediction,
    PredictionScore,
    SceneScore,
    ade_fde,
    calibration,
    fit_noise,
    fit_track,
    inflated_semi_axes,
    leave_one_scene_out,
    predict,
    predicted_obstacle,
)
from .robustness import RobustnessResult, nominal_scenario, robustness, scaled_scenario
from .safe_sets import (
    SAFE_SETS,
    SafeSet,
    SafeSetGrid,
    get_safe_set,
    register_safe_set,
    safe_set_area,
    safe_set_radius,
    safe_set_value,
)
from .scenario import (
    Obstacle,
    Scenario,
    ScenarioError,
    Sinusoid,
    Table,
    get_scenario,
    load_scenario,
    paper_scenario,
    scenario_from_dict,
    scenario_to_toml,
)
from .sweep import make_tasks, run_sweep, run_task, sweep_executor
from .tracks import SCENES, Track, TrackError, Tracks, load_tracks
from .uncertainty import (
    UNCERTAINTY_MODELS,
    Bounded,
    Growing,
    Tabulated,
    Uncertainty,
    register_uncertainty_model,
    uncertainty_from_dict,
)

__all__ = [
    "AreaEstimate",
    "BODY_SEMI_AXES",
    "BSplinePath",
    "Bounded",
    "CROWD_PLANNERS",
    "Calibration",
    "Certificate",
    "Conservativeness",
    "CrowdResult",
    "Episode",
    "FilterState",
    "GALLERY",
    "Growing",
    "MINIMIZERS",
    "NoiseFit",
    "Objective",
    "Obstacle",
    "PATH_FAMILIES",
    "PathFamily",
    "Prediction",
    "PredictionScore",
    "RobustnessResult",
    "SAFE_SETS",
    "SCENES",
    "SafeSet",
    "SafeSetGrid",
    "Scenario",
    "ScenarioError",
    "SceneScore",
    "Sinusoid",
    "SplinePath",
    "Table",
    "Tabulated",
    "Track",
    "TrackError",
    "Tracks",
    "UNCERTAINTY_MODELS",
    "Uncertainty",
    "ade_fde",
    "bspline_path",
    "calibration",
    "certify",
    "certify_best",
    "conservativeness",
    "de_minimize",
    "ellipse_extent",
    "ellipse_points",
    "ellipse_signed_distance",
    "episodes",
    "fit_noise",
    "fit_track",
    "ga",
    "gallery_scenario",
    "get_minimizer",
    "get_path",
    "get_safe_set",
    "get_scenario",
    "in_uncertain_set",
    "inflated_semi_axes",
    "leave_one_scene_out",
    "load_scenario",
    "load_tracks",
    "make_tasks",
    "nominal_scenario",
    "paper_path",
    "paper_scenario",
    "plan",
    "predict",
    "predicted_obstacle",
    "register_gallery_scenario",
    "register_minimizer",
    "register_path_family",
    "register_safe_set",
    "register_uncertainty_model",
    "resolve_path",
    "robustness",
    "run_sweep",
    "run_task",
    "safe_set_area",
    "safe_set_radius",
    "safe_set_value",
    "sample_admissible",
    "scaled_scenario",
    "scenario_from_dict",
    "scenario_from_spec",
    "scenario_to_toml",
    "simulate_crowd",
    "sweep_executor",
    "time_grid",
    "uncertain_box",
    "uncertain_set_area",
    "uncertain_set_radius",
    "uncertainty_from_dict",
    "world_aabb",
]

__version__ = "0.1.0"
