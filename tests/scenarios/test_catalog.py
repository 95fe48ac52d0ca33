"""The scenario catalog: built-ins load, every kind of bad input names file and key."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from scenarios import catalog
from scenarios.catalog import ScenarioError

S1_TEXT = (catalog.BUILTIN_DIR / "s1.toml").read_text()


def test_builtin_catalog_has_the_paper_scenarios():
    ids = {s.id for s in catalog.list_scenarios()}
    assert {"s1-v2", "s2-v2", "s3-v2", "mondego-v4"} <= ids


def test_table1_values_reach_the_search_parameters():
    s = catalog.load_scenario("s3")
    p = s.search
    assert (p.n_particles, p.resample_ess_fraction, p.sigma_m_gpm3, p.tau_d_gpm3) == (5000, 0.5, 10.0, 1.0)
    assert (p.theta1_m, p.theta2_m) == (5.0, 2.0)
    assert p.prior_x_m[1] - p.prior_x_m[0] == 150.0
    assert p.prior_y_m[1] - p.prior_y_m[0] == 30.0
    assert p.prior_q_gps == (0.01, 1000.0)
    assert p.prior_dy_m2ps == p.prior_dz_m2ps == (0.001, 0.2)
    assert p.flow_speed_mps == 1.0 and p.flow_direction_rad == pytest.approx(math.pi)
    assert s.success_radius_m == 5.0
    assert s.sensor.depth_m == 0.5 and s.sensor.rate_hz == 2.0


def test_mondego_describes_the_field_site():
    s = catalog.load_scenario("mondego-v4")
    d = s.domain
    assert (d.x_max_m - d.x_min_m, d.y_max_m - d.y_min_m, d.depth_m) == (100.0, 60.0, 2.0)
    assert (s.flow.speed_min_mps, s.flow.speed_max_mps) == (1.0, 2.0)
    assert s.sensor.baseline_uScm == 45.0
    assert s.exclusion_radius_m == 2.0
    assert 35.0 <= s.source.x_m - s.start.x_m <= 45.0
    assert s.search.likelihood == "gaussian" and s.search.sigma_m_gpm3 == 1.0  # matched to the site's readings
    assert s.search.kernel_bandwidth == catalog.load_scenario("s1").search.kernel_bandwidth  # one rule everywhere


def test_scenarios_are_frozen():
    s = catalog.load_scenario("s1")
    with pytest.raises(AttributeError):
        s.flow.speed_mps = 2.0  # type: ignore[misc]


def _bad(tmp_path: Path, text: str, name: str = "s1") -> str:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        catalog.load_scenario_file(path)
    message = str(info.value)
    assert message.startswith(str(path)), message
    return message


def test_typo_key_is_refused_naming_file_and_key(tmp_path):
    msg = _bad(tmp_path, S1_TEXT.replace("speed_mps = 1.0", "sped_mps = 1.0", 1))
    assert "flow.sped_mps: unknown key" in msg


def test_missing_key(tmp_path):
    msg = _bad(tmp_path, re.sub(r"release_rate_gps = [0-9.]+\n", "", S1_TEXT, count=1))
    assert "source.release_rate_gps: missing key" in msg


def test_missing_section(tmp_path):
    text = S1_TEXT.replace("[caps]\ntime_s = 3600.0\ndistance_m = 2000.0\n", "")
    assert "caps: missing key" in _bad(tmp_path, text)


def test_wrong_type(tmp_path):
    msg = _bad(tmp_path, S1_TEXT.replace("water_depth_m = 3.0", 'water_depth_m = "deep"'))
    assert "site.water_depth_m: expected a number" in msg


def test_integer_field_refuses_a_float(tmp_path):
    msg = _bad(tmp_path, S1_TEXT.replace("version = 2", "version = 2.5"))
    assert "version: expected an integer" in msg


def test_out_of_range(tmp_path):
    msg = _bad(tmp_path, re.sub(r"release_rate_gps = [0-9.]+", "release_rate_gps = -1.0", S1_TEXT, count=1))
    assert "source.release_rate_gps: expected > 0 g/s" in msg


def test_bad_pair(tmp_path):
    msg = _bad(tmp_path, S1_TEXT.replace("prior_x_m = [50.0, 200.0]", "prior_x_m = [50.0]"))
    assert "search.prior_x_m: expected a [low, high] pair" in msg
    msg = _bad(tmp_path, S1_TEXT.replace("prior_x_m = [50.0, 200.0]", "prior_x_m = [200.0, 50.0]"))
    assert "prior_x_m must be [low, high]" in msg


def test_cross_field_check(tmp_path):
    msg = _bad(tmp_path, S1_TEXT.replace("x_m = 140.0", "x_m = 400.0"))
    assert "source.x_m/source.y_m must lie inside the domain" in msg


def test_not_toml(tmp_path):
    assert "not valid TOML" in _bad(tmp_path, "this is = = not toml")


def test_name_must_match_file(tmp_path):
    assert "name: expected 'other'" in _bad(tmp_path, S1_TEXT, name="other")


def test_user_folder_adds_and_shadows(tmp_path):
    (tmp_path / "lake.toml").write_text(S1_TEXT.replace('name = "s1"', 'name = "lake"'))
    (tmp_path / "s1.toml").write_text(S1_TEXT.replace("version = 2", "version = 3"))
    ids = {s.id for s in catalog.list_scenarios([tmp_path])}
    assert {"lake-v2", "s1-v3", "s2-v2"} <= ids
    assert catalog.load_scenario("s1", [tmp_path]).version == 3
    with pytest.raises(ScenarioError, match="catalog holds 's1-v3'"):
        catalog.load_scenario("s1-v2", [tmp_path])


def test_unknown_scenario_lists_known():
    with pytest.raises(ScenarioError, match="unknown scenario 'nope'; known: .*mondego"):
        catalog.load_scenario("nope")


def test_missing_folder(tmp_path):
    with pytest.raises(ScenarioError, match="folder does not exist"):
        catalog.list_scenarios([tmp_path / "absent"])


def test_env_var_folder(tmp_path, monkeypatch):
    (tmp_path / "lake.toml").write_text(S1_TEXT.replace('name = "s1"', 'name = "lake"'))
    monkeypatch.setenv(catalog.SCENARIO_PATH_ENV, str(tmp_path))
    assert catalog.load_scenario("lake").id == "lake-v2"


def test_unknown_likelihood_is_refused(tmp_path):
    text = re.sub(r"(\[search\][^\n]*\n)", r'\1likelihood = "poisson"\n', S1_TEXT, count=1)
    msg = _bad(tmp_path, text)
    assert "likelihood must be one of gaussian, censored, intermittent, detection, got 'poisson'" in msg


def test_resample_move_is_read_from_the_search_table_and_checked(tmp_path):
    text = re.sub(r"(\[search\][^\n]*\n)", r'\1resample_move = "metropolis"\n', S1_TEXT, count=1)
    (tmp_path / "s1.toml").write_text(text)
    assert catalog.load_scenario_file(tmp_path / "s1.toml").search.resample_move == "metropolis"
    assert catalog.load_scenario("s1").search.resample_move == "kernel"
    msg = _bad(tmp_path, text.replace('"metropolis"', '"gibbs"'))
    assert "resample_move must be one of kernel, metropolis, got 'gibbs'" in msg


def test_the_paper_scenarios_keep_the_gaussian_likelihood():
    for name in ("s1", "s2", "s3"):
        assert catalog.load_scenario(name).search.likelihood == "gaussian"


def test_the_world_is_built_to_the_field_description():
    s = catalog.load_scenario("mondego")
    f = s.field
    assert s.domain.depth_m == f.site.water_depth_m and s.source.depth_m == f.site.release_depth_m
    assert (s.sensor.depth_m, s.sensor.rate_hz) == (f.probe.depth_m, f.probe.rate_hz)
    assert (s.platform.x_m, s.platform.y_m) == (s.source.x_m, s.source.y_m)
    # the SITL's probe (truth -> reading) and the boat's calibration (reading -> concentration) agree
    assert f.probe.concentration_gpm3(s.sensor.conductivity_uScm(12.5)) == pytest.approx(12.5)


def test_a_world_value_the_field_sets_is_not_written_twice(tmp_path):
    text = S1_TEXT.replace("y_max_m = 40.0\n", "y_max_m = 40.0\ndepth_m = 3.0\n", 1)
    assert "domain.depth_m: set by site.water_depth_m" in _bad(tmp_path, text)


def test_the_platform_is_where_the_source_is(tmp_path):
    text = (catalog.BUILTIN_DIR / "mondego.toml").read_text().replace("[platform]          # the release platform's "
                                                                      "exclusion circle (the source is released "
                                                                      "from it)\nx_m = 75.0", "[platform]\nx_m = 70.0")
    assert "must be the source's position" in _bad(tmp_path, text, name="mondego")


def test_an_unknown_table_is_refused(tmp_path):
    assert "plumes: unknown key (known keys here:" in _bad(tmp_path, S1_TEXT + "\n[plumes]\nx = 1\n")
