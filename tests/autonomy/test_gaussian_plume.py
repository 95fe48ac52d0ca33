"""The Gaussian plume model: the numba kernel against the brute-force reference and analytic limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autonomy.belief.dense32 import plume_dense32
from autonomy.belief.gaussian_plume import (
    C_ASW,
    C_GQ,
    C_KZ,
    C_PF,
    G_A,
    G_EXP_E,
    G_INV_A,
    K_THICK_C,
    K_THIN_C,
    PlumeKernel,
    concentration,
    concentration_reference,
    geometry_tables,
    plume_evaluate,
    plume_prepare,
    plume_select,
)

PRIOR = ((50.0, 200.0), (-15.0, 15.0), (0.01, 1000.0), (0.001, 0.2), (0.001, 0.2))


def prior_sample(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(lo, hi, n) for lo, hi in PRIOR])


def both(x: float, y: float, theta: np.ndarray, **geo: float) -> tuple[np.ndarray, np.ndarray]:
    return concentration(x, y, theta, **geo), concentration_reference(x, y, theta, **geo)


GEOMETRIES = [  # water depth, sensor depth, source depth: the scenarios' and the corners
    (3.0, 0.5, 0.5), (2.0, 0.5, 0.2), (0.5, 0.5, 0.0), (10.0, 0.1, 9.0), (3.0, 0.0, 0.0), (3.0, 3.0, 3.0),
]


@pytest.mark.parametrize(("depth", "z", "h"), GEOMETRIES)
@pytest.mark.parametrize("flow_direction_rad", [math.pi, 0.3])
def test_kernel_matches_reference(depth, z, h, flow_direction_rad):
    theta = prior_sample(4000, seed=1)
    geo = dict(flow_speed_mps=1.3, flow_direction_rad=flow_direction_rad, water_depth_m=depth,
               sensor_depth_m=z, source_depth_m=h)
    seen = 0
    for x, y in [(60.0, 0.0), (100.0, 5.0), (140.0, -3.0), (199.0, 14.0), (230.0, 40.0), (120.0, -50.0)]:
        got, ref = both(x, y, theta, **geo)
        # 1e-200 g/m^3: the kernel drops terms below ~1e-250 (no subnormal arithmetic)
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-200)
        seen += np.count_nonzero(ref > 1e-3)
    assert seen > 2000  # the comparison covers real plumes, not just zeros


def test_kernel_covers_thin_and_thick_plumes_alike():
    # one source seen from 1 mm to 150 m downstream spans sigma_z/H from 0.001 to 2
    geo = dict(flow_speed_mps=1.0, flow_direction_rad=math.pi, water_depth_m=3.0, sensor_depth_m=0.4,
               source_depth_m=0.7)
    theta = np.array([[200.0, 0.3, 5.0, 0.02, 0.03]])
    for a in np.geomspace(1e-3, 150.0, 400):
        got, ref = both(200.0 - a, 0.0, theta, **geo)
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-200)


def test_zero_upstream_and_plume_points_along_the_flow():
    theta = np.array([100.0, 0.0, 10.0, 0.05, 0.05])
    geo = dict(flow_speed_mps=1.0, water_depth_m=3.0, sensor_depth_m=0.5, source_depth_m=0.5)
    # flow towards west (u_d = pi): plume to the west of the source, nothing east
    assert concentration(90.0, 0.0, theta, flow_direction_rad=math.pi, **geo)[0] > 1.0
    assert concentration(110.0, 0.0, theta, flow_direction_rad=math.pi, **geo)[0] == 0.0
    assert concentration(100.0, 0.0, theta, flow_direction_rad=math.pi, **geo)[0] == 0.0
    # flow towards north: plume to the north
    assert concentration(100.0, 10.0, theta, flow_direction_rad=math.pi / 2, **geo)[0] > 1.0
    assert concentration(100.0, -10.0, theta, flow_direction_rad=math.pi / 2, **geo)[0] == 0.0
    # symmetric crosswind
    c = [concentration(90.0, y, theta, flow_direction_rad=math.pi, **geo)[0] for y in (-1.5, 1.5)]
    assert c[0] == pytest.approx(c[1], rel=1e-12)


def test_deep_water_limit_is_the_ground_reflected_textbook_plume():
    # z = h = 0 at the surface, the bed far away: C = Q / (2 pi a sqrt(Dy Dz)) exp(-u y^2 / (4 Dy a))
    q, dy, dz, u = 7.0, 0.05, 0.02, 0.8
    theta = np.array([0.0, 0.0, q, dy, dz])
    for a, y in [(5.0, 0.0), (20.0, 0.7), (60.0, -2.0)]:
        expected = q / (2 * math.pi * a * math.sqrt(dy * dz)) * math.exp(-u * y * y / (4 * dy * a))
        for f in (concentration, concentration_reference):
            got = f(a, y, theta, flow_speed_mps=u, flow_direction_rad=0.0, water_depth_m=200.0, sensor_depth_m=0.0,
                    source_depth_m=0.0)[0]
            assert got == pytest.approx(expected, rel=1e-12)


def test_well_mixed_limit_is_the_depth_averaged_plume():
    # sigma_z >> H: C -> Q / (sqrt(2 pi) u sigma_y H) exp(-c^2 / (2 sigma_y^2)) whatever the depths
    q, dy, dz, u, depth, a, c = 3.0, 0.04, 0.2, 1.0, 0.5, 100.0, 1.0
    sig_y = math.sqrt(2 * dy * a / u)
    expected = q / (math.sqrt(2 * math.pi) * u * sig_y * depth) * math.exp(-c * c / (2 * sig_y**2))
    theta = np.array([0.0, 0.0, q, dy, dz])
    for z, h in [(0.0, 0.5), (0.25, 0.1), (0.5, 0.5)]:
        got = concentration(a, c, theta, flow_speed_mps=u, flow_direction_rad=0.0, water_depth_m=depth,
                            sensor_depth_m=z, source_depth_m=h)[0]
        assert got == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("a", [0.5, 5.0, 80.0])
def test_flux_through_a_cross_section_is_the_release_rate(a):
    # u * integral over the water column and across the plume of C = Q (reflecting surface and bed)
    q, dy, dz, u, depth, h = 2.0, 0.03, 0.01, 1.2, 2.0, 0.6
    theta = np.array([0.0, 0.0, q, dy, dz])
    sig_y = math.sqrt(2 * dy * a / u)
    ys = np.linspace(-8 * sig_y, 8 * sig_y, 801)
    zs = np.linspace(0.0, depth, 801)
    geo = dict(flow_speed_mps=u, flow_direction_rad=0.0, water_depth_m=depth, source_depth_m=h)
    # C factorises into crosswind and vertical profiles: integrate each on its own
    across = np.array([concentration_reference(a, y, theta, sensor_depth_m=h, **geo)[0] for y in ys])
    column = np.array([concentration_reference(a, 0.0, theta, sensor_depth_m=z, **geo)[0] for z in zs])
    centre = concentration_reference(a, 0.0, theta, sensor_depth_m=h, **geo)[0]
    flux = u * np.trapezoid(across, ys) * np.trapezoid(column, zs) / centre
    assert flux == pytest.approx(q, rel=1e-6)


def test_vectorised_over_particles_and_single_row():
    theta = prior_sample(7, seed=3)
    geo = dict(flow_speed_mps=1.0, flow_direction_rad=math.pi, water_depth_m=3.0, sensor_depth_m=0.5,
               source_depth_m=0.5)
    many = concentration(60.0, 1.0, theta, **geo)
    assert many.shape == (7,)
    for i in range(7):
        assert concentration(60.0, 1.0, theta[i], **geo)[0] == many[i]


def test_geometry_tables_are_long_enough():
    img_d2, coef = geometry_tables(3.0, 0.5, 0.5)
    assert np.all(np.diff(img_d2) >= 0) and 2 <= img_d2.size <= 6
    assert coef.size >= 10


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(flow_speed_mps=0.0), "flow_speed_mps"),
    (dict(water_depth_m=-1.0), "water_depth_m"),
    (dict(sensor_depth_m=4.0), "sensor_depth_m"),
    (dict(source_depth_m=-0.1), "source_depth_m"),
    (dict(source_depth_m=math.nan), "source_depth_m"),
])
def test_bad_geometry_is_named(kwargs, match):
    geo = dict(flow_speed_mps=1.0, flow_direction_rad=0.0, water_depth_m=3.0, sensor_depth_m=0.5,
               source_depth_m=0.5) | kwargs
    with pytest.raises(ValueError, match=match):
        concentration(0.0, 0.0, np.array([1.0, 0.0, 1.0, 0.1, 0.1]), **geo)


@pytest.mark.parametrize("theta", [np.zeros((3, 4)), np.array([1.0, 0.0, 1.0, 0.0, 0.1]),
                                   np.array([1.0, np.nan, 1.0, 0.1, 0.1])])
def test_bad_theta_is_refused(theta):
    with pytest.raises(ValueError, match="theta"):
        concentration(0.0, 0.0, theta, flow_speed_mps=1.0, flow_direction_rad=0.0, water_depth_m=3.0,
                      sensor_depth_m=0.5, source_depth_m=0.5)


@settings(max_examples=60, deadline=None)
@given(depth=st.floats(0.3, 20.0), z_frac=st.floats(0.0, 1.0), h_frac=st.floats(0.0, 1.0),
       u=st.floats(0.1, 3.0), u_d=st.floats(-math.pi, math.pi), a=st.floats(1e-3, 300.0), c=st.floats(-30.0, 30.0),
       q=st.floats(0.01, 1000.0), dy=st.floats(0.001, 0.2), dz=st.floats(0.001, 0.2))
def test_kernel_matches_reference_anywhere(depth, z_frac, h_frac, u, u_d, a, c, q, dy, dz):
    # the agent a metres downstream and c to the left of a source at the origin
    x, y = a * math.cos(u_d) - c * math.sin(u_d), a * math.sin(u_d) + c * math.cos(u_d)
    theta = np.array([0.0, 0.0, q, dy, dz])
    got, ref = both(x, y, theta, flow_speed_mps=u, flow_direction_rad=u_d, water_depth_m=depth,
                    sensor_depth_m=z_frac * depth, source_depth_m=h_frac * depth)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-200)


@pytest.mark.parametrize(("depth", "z", "h"), GEOMETRIES)
def test_dense_float32_kernel_is_the_selected_kernel_to_float32_precision(depth, z, h):
    n = 3000
    kernel = PlumeKernel(n, flow_speed_mps=1.3, flow_direction_rad=math.pi, water_depth_m=depth, sensor_depth_m=z,
                         source_depth_m=h)
    theta = prior_sample(n, seed=2)
    theta[::2, 4] = 2e-4  # slow vertical mixing: thin plumes far downstream, in every geometry
    kernel.set_particles(np.ascontiguousarray(theta.T))
    dense = np.empty(n)
    kinds = set()
    for x, y in [(60.0, 0.0), (100.0, 5.0), (140.0, -3.0), (199.0, 14.0)]:
        for lin, quad, threshold in [(0.0, 0.0, -1.0), (0.05, 0.005, 1e-12)]:
            n_keep = plume_prepare(x, y, kernel.cos_d, kernel.sin_d, kernel.k, kernel.geo, lin, quad, threshold)
            n_thin, n_thick = plume_select(kernel.k, kernel.geo, lin, quad, threshold, kernel.thin_i, kernel.thick_i)
            assert n_keep == n_thin + n_thick
            kinds.update(["thin"] * (n_thin > 100) + ["thick"] * (n_thick > 100) + ["unseen"] * (n_keep < n - 100))
            plume_evaluate(n_thin, n_thick, kernel.thin_i, kernel.thick_i, kernel.k, kernel.geo, kernel.img_d2,
                           kernel.coef, kernel.pack)
            selected = np.zeros(n)
            selected[kernel.thin_i[:n_thin]] = kernel.pack[K_THIN_C, :n_thin]
            selected[kernel.thick_i[:n_thick]] = kernel.pack[K_THICK_C, :n_thick]
            plume_dense32(kernel.k32, kernel.geo, kernel.img32_d2, kernel.coef, lin, quad, threshold, kernel.scratch32,
                          dense)
            assert np.all(dense[selected == 0] == 0)  # the same selection (float32 flushes below ~1e-38 too)
            # float32 (ulp 6e-8): a thin plume's images are exps of exponents X = kz d^2 / a, whose rounding
            # costs up to 2 X ulp; a thick plume's series sums powers up to q^100 (100 ulp of q) that cancel where
            # sensor and source are far apart in depth, so its error is relative to the sum of its terms
            k, geo = kernel.k, kernel.geo
            x_first = k[C_KZ] * geo[G_INV_A] * kernel.img_d2[1 if kernel.img_d2[0] == 0 else 0]
            q = np.exp(-k[C_GQ] * np.maximum(geo[G_A], 0.0))
            terms = 1.0 + sum(abs(c) * q ** ((j + 1) ** 2) for j, c in enumerate(kernel.coef))
            bound = np.where(geo[G_A] > k[C_ASW], 2e-5 * k[C_PF] * np.sqrt(geo[G_INV_A]) * geo[G_EXP_E] * terms,
                             (2e-6 + 2.0**-22 * x_first) * selected)
            err = np.abs(dense - selected)
            assert np.all(err <= bound + 1e-30)
    assert kinds == {"thin", "thick", "unseen"}
