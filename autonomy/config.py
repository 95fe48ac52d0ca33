"""Search parameters (the paper's Table 1) and strategy parameters.

These are what the autonomy knows about the search; the scenario loader fills them from
TOML using the metadata of each field (unit, bounds, description).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

LIKELIHOODS: tuple[str, ...] = ("gaussian", "censored", "intermittent", "detection")
"""The belief's measurement models (``autonomy.belief.particle_filter``); "gaussian" is the paper's."""
RESAMPLE_MOVES: tuple[str, ...] = ("kernel", "metropolis")
"""How resampled copies are moved (``autonomy.belief.particle_filter``); "kernel" is the default."""


def spec(doc: str, unit: str = "", **bounds: float) -> dict:
    """Field metadata: a description, a unit and optional ``min``/``max``/``gt`` bounds."""
    return {"doc": doc, "unit": unit, **bounds}


def _check_range(name: str, pair: tuple[float, float]) -> None:
    if not pair[0] < pair[1]:
        raise ValueError(f"{name} must be [low, high] with low < high, got {list(pair)}")


@dataclass(frozen=True)
class SearchParams:
    """Inference and decision parameters, and the prior over theta = [x_s, y_s, Q, D_y, D_z]."""

    prior_x_m: tuple[float, float] = field(metadata=spec("uniform prior on x_s: U(x', x'+150)", "m"))
    prior_y_m: tuple[float, float] = field(metadata=spec("uniform prior on y_s: U(y', y'+30)", "m"))
    n_particles: int = field(default=5000, metadata=spec("particles N", "", min=10))
    resample_ess_fraction: float = field(
        default=0.5, metadata=spec("resample when ESS < this fraction of N", "", gt=0, max=1)
    )
    sigma_m_gpm3: float = field(default=10.0, metadata=spec("likelihood spread sigma_m", "g/m^3", gt=0))
    tau_d_gpm3: float = field(default=1.0, metadata=spec("detection threshold tau_d", "g/m^3", gt=0))
    theta1_m: float = field(default=5.0, metadata=spec("uncertainty threshold theta_1 for declaration", "m", gt=0))
    theta2_m: float = field(default=2.0, metadata=spec("proximity threshold theta_2 to the estimate", "m", gt=0))
    prior_q_gps: tuple[float, float] = field(default=(0.01, 1000.0), metadata=spec("uniform prior on Q", "g/s"))
    prior_dy_m2ps: tuple[float, float] = field(default=(0.001, 0.2), metadata=spec("uniform prior on D_y", "m^2/s"))
    prior_dz_m2ps: tuple[float, float] = field(default=(0.001, 0.2), metadata=spec("uniform prior on D_z", "m^2/s"))
    flow_speed_mps: float = field(default=1.0, metadata=spec("measured flow speed u_s", "m/s", gt=0))
    flow_direction_rad: float = field(
        default=math.pi, metadata=spec("measured flow direction u_d (towards, ENU)", "rad",
                                       min=-2 * math.pi, max=2 * math.pi)
    )
    agent_speed_mps: float = field(default=0.5, metadata=spec("speed between goals", "m/s", gt=0))
    miss_probability: float = field(
        default=0.1, metadata=spec("censored and intermittent likelihoods: chance P_m that the plume is there but "
                                   "no filament is at the probe", "",
                                   gt=0, max=1)
    )
    detection_scale_gpm3: float = field(
        default=3.0, metadata=spec("detection likelihood: the modelled mean concentration c_0 at which a reading "
                                   "reaches tau_d with probability 1 - 1/e (p = 1 - exp(-C / c_0)); 3: fitted on "
                                   "mondego's filaments (docs/calibration.md, session 12)", "g/m^3", gt=0)
    )
    false_alarm_probability: float = field(
        default=0.01, metadata=spec("detection likelihood: chance epsilon of a reading at or above tau_d where the "
                                    "model puts no plume", "", gt=0, max=1)
    )
    likelihood: str = field(
        default="gaussian", metadata=spec("measurement model of the belief: " + ", ".join(LIKELIHOODS)
                                          + " (gaussian: the paper's)")
    )
    kernel_bandwidth: float = field(
        default=0.5, metadata=spec("regularisation after resampling: every copy p becomes a p + (1 - a) m + h L e "
                                   "with m, L L^T the cloud's own weighted mean and covariance, h this multiple "
                                   "of the optimal bandwidth (4 / (N (d + 2)))^(1 / (d + 4)) and a = sqrt(1 - h^2) "
                                   "(regularised particle filter with Liu-West shrinkage; 0: none). 0.5: half "
                                   "the optimal bandwidth, advised for multimodal densities", "", min=0, max=5)
    )
    resample_move: str = field(
        default="kernel", metadata=spec("how resampled copies move: kernel (the regularisation above) or "
                                        "metropolis (resample-move: a Gaussian random-walk step of the same "
                                        "kernel's width, accepted by Metropolis-Hastings on the likelihood of "
                                        "every reading so far, so no move forgets a reading; slower, and measured "
                                        "worse on the scenarios: docs/calibration.md, session 15)")
    )

    def __post_init__(self) -> None:
        for name in ("prior_x_m", "prior_y_m", "prior_q_gps", "prior_dy_m2ps", "prior_dz_m2ps"):
            _check_range(name, getattr(self, name))
        if self.prior_q_gps[0] <= 0 or self.prior_dy_m2ps[0] <= 0 or self.prior_dz_m2ps[0] <= 0:
            raise ValueError("prior_q_gps, prior_dy_m2ps and prior_dz_m2ps must be positive")
        if self.likelihood not in LIKELIHOODS:
            raise ValueError(f"likelihood must be one of {', '.join(LIKELIHOODS)}, got {self.likelihood!r}")
        if self.likelihood == "intermittent" and not self.miss_probability < 1:
            raise ValueError("the intermittent likelihood needs miss_probability < 1")
        if self.resample_move not in RESAMPLE_MOVES:
            raise ValueError(f"resample_move must be one of {', '.join(RESAMPLE_MOVES)}, got {self.resample_move!r}")


@dataclass(frozen=True)
class StrategyParams:
    """Behaviour parameters. Hybrid and Fast-Cognitive derive theirs from the belief; the
    fixed ones here are the plume-search zig-zag, the crossflow deviation, the declaration
    ellipse scale and the Silkworm-Moth and Infotaxis baselines' settings."""

    zigzag_angle_deg: float = field(
        default=60.0, metadata=spec("plume search: leg angle from upflow", "deg", gt=0, max=90)
    )
    zigzag_leg_m: float = field(
        default=20.0, metadata=spec("plume search: shortest leg (the legs span the prior's crossflow width)", "m",
                                    gt=0)
    )
    crossflow_angle_deg: float = field(
        default=80.0, metadata=spec("deviation gamma of the crossflow vector from the source direction", "deg",
                                    gt=0, max=180)
    )
    crossflow_angle_min_deg: float = field(
        default=0.0, metadata=spec("Hybrid: the crossflow deviation as the belief converges, gamma_t = gamma_min + "
                                   "(gamma - gamma_min) U_t / U_1 (the paper: wider deviations under high "
                                   "uncertainty, increasingly source-directed as the belief converges; equal to "
                                   "crossflow_angle_deg: gamma fixed)", "deg", min=0, max=180)
    )
    contact_hold_s: float = field(
        default=20.0, metadata=spec("contact with the plume lasts this long after the newest detection: a shorter "
                                   "gap between detections is not a loss of contact (20 s: chosen on campaign seed 1 "
                                   "from 0, 2, 5, 10, 20, 30 s; docs/calibration.md, session 6)", "s", min=0)
    )
    plume_lost_s: float = field(
        default=300.0, metadata=spec("Hybrid: the plume counts as lost after this long without a reading >= tau_d, "
                                     "and the Initial Plume Search runs again from where the agent is (inf: never; "
                                     "300 s: chosen on campaign seed 1 from 120 s, 300 s and inf; "
                                     "docs/calibration.md, session 13)", "s", gt=0)
    )
    crossflow_cycle_m: float = field(
        default=2.0, metadata=spec("Hybrid: a crossflow goal within this distance of the one two decisions back, "
                                   "both legs flown to arrival (no detection between), is a 2-cycle of v_x (two legs "
                                   "that cancel near a diffuse estimate): the plume counts as lost, as after "
                                   "plume_lost_s (0: never; 2 m: theta_2's default; docs/calibration.md, session 18)",
                                   "m", min=0)
    )
    source_step_sigmas: float = field(
        default=3.0, metadata=spec("source-directed step l_e in estimated plume widths sigma_y", "", gt=0)
    )
    min_step_m: float = field(default=1.0, metadata=spec("shortest belief-derived step", "m", gt=0))
    max_step_m: float = field(default=30.0, metadata=spec("longest belief-derived step", "m", gt=0))
    ellipse_scale: float = field(
        default=2.0, metadata=spec("declaration ellipse radii per standard deviation of x_s, y_s", "", gt=0)
    )
    ellipse_min_radius_m: float = field(default=1.0, metadata=spec("smallest declaration ellipse radius", "m", gt=0))
    ellipse_points: int = field(default=8, metadata=spec("waypoints of the declaration ellipse", "", min=3))
    move_timeout_factor: float = field(
        default=3.0, metadata=spec("a goal is abandoned after this many times its travel time at agent speed", "",
                                   min=1)
    )
    move_timeout_margin_s: float = field(
        default=10.0, metadata=spec("added to every goal's time budget", "s", min=0)
    )
    sensor_timeout_s: float = field(
        default=10.0, metadata=spec("the mission fails when no new sample arrives for this long", "s", gt=0)
    )
    surge_length_m: float = field(default=5.0, metadata=spec("Silkworm-Moth surge length l_s", "m", gt=0))
    cast_angle_deg: float = field(default=90.0, metadata=spec("Silkworm-Moth cast angle alpha_c", "deg", gt=0, max=180))
    cast_length_m: float = field(default=8.0, metadata=spec("Silkworm-Moth cast length l_c", "m", gt=0))
    cast_legs: int = field(default=3, metadata=spec("Silkworm-Moth cast legs before the spiral", "", min=1))
    spiral_step_m: float = field(default=2.0, metadata=spec("Silkworm-Moth spiral growth per leg pair", "m", gt=0))
    infotaxis_step_m: float = field(default=5.0, metadata=spec("Infotaxis candidate move length", "m", gt=0))
    infotaxis_directions: int = field(
        default=8, metadata=spec("Infotaxis candidate moves, evenly spaced headings", "", min=2)
    )
    infotaxis_outcomes: int = field(
        default=8, metadata=spec("Infotaxis reading bins (below tau_d, then sigma_m wide)", "", min=2)
    )
    infotaxis_cell_m: float = field(
        default=1.0, metadata=spec("Infotaxis entropy grid cell over (x_s, y_s)", "m", gt=0)
    )
    contact_mean_in_s: float = field(
        default=20.0, metadata=spec("Weighted: mean time in the plume before the agent leaves it (contact filter)",
                                    "s", gt=0)
    )
    contact_mean_out_s: float = field(
        default=60.0, metadata=spec("Weighted: mean time out of the plume before the agent meets it again", "s",
                                    gt=0)
    )
    contact_p_detect_in: float = field(
        default=0.3, metadata=spec("Weighted: probability that a reading inside the plume reaches tau_d "
                                   "(the plume's intermittency)", "", gt=0, max=1)
    )
    contact_p_detect_out: float = field(
        default=0.01, metadata=spec("Weighted: probability that a reading outside the plume reaches tau_d "
                                    "(false alarms)", "", min=0, max=1)
    )
    map_cell_m: float = field(default=2.0, metadata=spec("Weighted: cell of the map of readings", "m", gt=0))
    map_decay_s: float = field(
        default=120.0, metadata=spec("Weighted: readings on the map fade by e every this long", "s", gt=0)
    )
    map_radius_m: float = field(
        default=6.0, metadata=spec("Weighted: a crossflow side's promise is the map's evidence within this "
                                   "radius of its goal", "m", gt=0)
    )
    withdraw_uncertainty_factor: float = field(
        default=1.5, metadata=spec("Weighted: the declaration is withdrawn while its ellipse is flown if U_t "
                                   "exceeds this many times theta_1 (or the estimate moves theta_2 away)", "",
                                   min=1)
    )

    def __post_init__(self) -> None:
        if not self.min_step_m <= self.max_step_m:
            raise ValueError("min_step_m must not exceed max_step_m")
        if not self.contact_p_detect_out < self.contact_p_detect_in:
            raise ValueError("contact_p_detect_out must be below contact_p_detect_in")


@dataclass(frozen=True)
class Caps:
    """Limits that end a search as a failure."""

    time_s: float = field(metadata=spec("longest search time", "s", gt=0))
    distance_m: float = field(metadata=spec("longest travelled distance", "m", gt=0))
