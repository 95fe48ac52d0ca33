"""Belief metrics against hand-computed values."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from autonomy.belief import (
    ParticleBelief,
    estimate_map,
    estimate_mean,
    plume_boundaries,
    plume_width_m,
    source_std_m,
    summary,
    uncertainty_m,
)
from autonomy.belief.metrics import M_MAP, M_MEAN, M_VAR_X, M_VAR_Y, N_MOMENTS, cloud_moments
from autonomy.config import SearchParams

GEO = dict(water_depth_m=3.0, sensor_depth_m=0.5, source_depth_m=0.5)


def belief(theta: np.ndarray, weights: np.ndarray | None = None, flow_direction_rad: float = math.pi,
           **search: float) -> ParticleBelief:
    params = SearchParams(prior_x_m=(0.0, 200.0), prior_y_m=(-50.0, 50.0), n_particles=len(theta),
                          flow_direction_rad=flow_direction_rad, **search)
    b = ParticleBelief(params, rng=np.random.default_rng(0), **GEO)
    b.set_particles(theta, weights)
    return b


CLOUD = np.array([[100.0, 0.0, 10.0, 0.05, 0.02], [104.0, 2.0, 30.0, 0.07, 0.04], [98.0, -3.0, 20.0, 0.03, 0.06]])
WEIGHTS = np.array([2.0, 1.0, 1.0])


def test_mean_std_and_uncertainty_by_hand():
    b = belief(CLOUD, WEIGHTS)
    w = WEIGHTS / WEIGHTS.sum()
    mean = w @ CLOUD
    np.testing.assert_allclose(estimate_mean(b), mean, rtol=1e-14)
    var_x = w @ (CLOUD[:, 0] - mean[0]) ** 2
    var_y = w @ (CLOUD[:, 1] - mean[1]) ** 2
    assert source_std_m(b) == pytest.approx((math.sqrt(var_x), math.sqrt(var_y)), rel=1e-12)
    assert uncertainty_m(b) == pytest.approx(math.sqrt(var_x + var_y), rel=1e-12)


def test_map_is_the_particle_that_explains_the_readings_best():
    truth = CLOUD[1]
    b = belief(CLOUD)
    for x in np.linspace(60.0, 95.0, 30):
        b.update(x, 2.0, float(b.predict(x, 2.0, truth)[0]))
    np.testing.assert_array_equal(estimate_map(b), truth)


def test_plume_width_is_sigma_y_downstream_and_zero_upstream():
    b = belief(np.tile(CLOUD[0], (4, 1)), flow_speed_mps=1.25)
    # flow towards west: 20 m downstream of (100, 0) is x = 80
    assert plume_width_m(b, 80.0, 3.0) == pytest.approx(math.sqrt(2 * 0.05 * 20.0 / 1.25), rel=1e-12)
    assert plume_width_m(b, 120.0, 0.0) == 0.0


@pytest.mark.parametrize(("flow_direction_rad", "left_unit"), [(math.pi, (0.0, -1.0)), (math.pi / 2, (-1.0, 0.0))])
def test_boundaries_are_the_tau_d_contour_left_and_right_of_the_flow(flow_direction_rad, left_unit):
    theta = np.array([100.0, 0.0, 40.0, 0.05, 0.02])
    b = belief(np.tile(theta, (4, 1)), flow_direction_rad=flow_direction_rad)
    ux, uy = math.cos(flow_direction_rad), math.sin(flow_direction_rad)
    centre = (100.0 + 15.0 * ux, 15.0 * uy)
    agent = (centre[0] - 2.5 * left_unit[0], centre[1] - 2.5 * left_unit[1])  # 2.5 m to the right of the axis
    pb = plume_boundaries(b, *agent)
    assert pb.centre_xy_m == pytest.approx(centre, abs=1e-9)
    assert pb.half_width_m > 0
    for edge, sign in ((pb.left_xy_m, 1.0), (pb.right_xy_m, -1.0)):
        assert edge == pytest.approx((centre[0] + sign * pb.half_width_m * left_unit[0],
                                      centre[1] + sign * pb.half_width_m * left_unit[1]), abs=1e-9)
        assert b.predict(*edge, theta)[0] == pytest.approx(b.search.tau_d_gpm3, rel=1e-9)
    assert pb.centreline_gpm3 == pytest.approx(b.predict(*centre, theta)[0], rel=1e-12)
    assert pb.farther == "left"
    assert pb.farther_xy_m == pb.left_xy_m
    assert pb.left_distance_m == pytest.approx(2.5 + pb.half_width_m, rel=1e-9)
    assert pb.right_distance_m == pytest.approx(abs(2.5 - pb.half_width_m), rel=1e-9)
    mirrored = (centre[0] + 2.5 * left_unit[0], centre[1] + 2.5 * left_unit[1])
    assert plume_boundaries(b, *mirrored).farther == "right"


def test_no_detectable_plume_gives_zero_half_width():
    b = belief(np.tile(np.array([100.0, 0.0, 0.5, 0.2, 0.2]), (4, 1)))
    far = plume_boundaries(b, 10.0, 4.0)  # 90 m downstream: the axis is below tau_d
    assert 0 < far.centreline_gpm3 < 1.0 and far.half_width_m == 0.0
    assert far.left_xy_m == far.right_xy_m == far.centre_xy_m
    upstream = plume_boundaries(b, 130.0, 4.0)
    assert upstream.half_width_m == 0.0 and upstream.centreline_gpm3 == 0.0
    assert upstream.centre_xy_m == pytest.approx((130.0, 0.0))
    assert upstream.farther_distance_m == pytest.approx(4.0)


def test_summary_collects_everything_and_serialises():
    b = belief(CLOUD, WEIGHTS)
    b.update(90.0, 0.0, 3.0)
    b.update(90.0, 0.0, math.nan)
    s = summary(b, 90.0, 1.0)
    assert s.mean == pytest.approx(tuple(estimate_mean(b)))
    assert s.map == tuple(estimate_map(b))
    assert s.uncertainty_m == pytest.approx(uncertainty_m(b))
    assert s.source_std_m == pytest.approx(source_std_m(b))
    assert s.plume_width_m == pytest.approx(plume_width_m(b, 90.0, 1.0))
    assert s.boundaries == plume_boundaries(b, 90.0, 1.0)
    assert (s.n_updates, s.n_rejected, s.n_resamples) == (1, 1, 0)
    record = json.loads(json.dumps(s.as_dict()))
    assert record["boundaries"]["farther"] in ("left", "right")
    assert record["agent_xy_m"] == [90.0, 1.0]


def test_bad_agent_position_is_named():
    b = belief(CLOUD)
    with pytest.raises(ValueError, match="position"):
        plume_width_m(b, math.inf, 0.0)


def test_metrics_work_on_a_full_size_belief():
    b = ParticleBelief(replace(SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0))),
                       rng=np.random.default_rng(1), **GEO)
    s = summary(b, 60.0, 0.0)
    # the uniform prior: std of U(a, a + w) is w / sqrt(12)
    assert s.source_std_m == pytest.approx((150 / math.sqrt(12), 30 / math.sqrt(12)), rel=0.03)
    assert s.ess == pytest.approx(5000.0)


def test_moments_kernel_matches_numpy_reference():
    rng = np.random.default_rng(7)
    n = 5000
    theta = np.array([rng.normal(140.0, 3.0, n), rng.normal(2.0, 1.0, n), rng.uniform(1.0, 900.0, n),
                      rng.uniform(0.001, 0.2, n), rng.uniform(0.001, 0.2, n)])
    w = rng.random(n) ** 20 * 1e-30  # any scale; many weights ~0
    w[:50] = 0.0
    llh = np.minimum(rng.normal(0.0, 3.0, n), 4.0)  # ties: the first of the largest is the MAP
    out = np.empty(N_MOMENTS)
    cloud_moments(theta, w, llh, out)
    p = w / w.sum()
    mean = theta @ p
    np.testing.assert_allclose(out[M_MEAN:M_MEAN + 5], mean, rtol=1e-12)
    np.testing.assert_allclose(out[[M_VAR_X, M_VAR_Y]], ((theta[:2] - mean[:2, None]) ** 2) @ p, rtol=1e-10)
    assert out[M_MAP] == np.argmax(llh) and np.count_nonzero(llh == llh.max()) > 1


def test_summary_is_the_separate_metrics_on_a_full_size_belief():
    b = ParticleBelief(SearchParams(prior_x_m=(50.0, 200.0), prior_y_m=(-15.0, 15.0)), rng=np.random.default_rng(3),
                       **GEO)
    for x in np.linspace(60.0, 120.0, 40):
        b.update(x, 1.0, 4.0)
    s = summary(b, 100.0, 2.0)
    assert s.mean == pytest.approx(tuple(b.weights @ b.particles), rel=1e-12)
    assert s.map == tuple(estimate_map(b))
    assert s.uncertainty_m == uncertainty_m(b) and s.source_std_m == source_std_m(b)
    assert s.boundaries == plume_boundaries(b, 100.0, 2.0)
    theta = np.array(s.mean)
    assert s.boundaries.centreline_gpm3 == b.predict(*s.boundaries.centre_xy_m, theta)[0]  # the same kernel
