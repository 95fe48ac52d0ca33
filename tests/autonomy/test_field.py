"""Field files: a site's configuration with no world in it; a scenario contains one."""

from __future__ import annotations

from pathlib import Path

import pytest

from autonomy.field import load_field
from autonomy.tomlconfig import ConfigError
from scenarios import catalog

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "fields" / "my-river.toml"


def test_the_example_field_file_loads_without_a_world():
    config = load_field(EXAMPLE)
    assert config.id == "my-river-v1"
    assert (config.platform.x_m, config.platform.radius_m) == (60.0, 2.0)
    assert config.probe.concentration_gpm3(124.0) == pytest.approx(2.0)
    assert config.search.n_particles == 5000  # Table 1's default
    belief = config.make_belief(__import__("numpy").random.default_rng(0))
    assert belief.water_depth_m == 3.0


def test_a_scenario_file_is_a_field_file():
    path = catalog.scenario_path("mondego")
    assert load_field(path) == catalog.load_scenario("mondego").field


def test_bad_field_files_name_file_and_key(tmp_path):
    text = EXAMPLE.read_text()
    bad = tmp_path / "my-river.toml"
    bad.write_text(text.replace("baseline_uScm = 120.0", "baseline_uScm = -1.0"))
    with pytest.raises(ConfigError, match=r"my-river.toml: probe.baseline_uScm: expected >= 0"):
        load_field(bad)
    bad.write_text(text.replace("[probe]", "[prob]"))
    with pytest.raises(ConfigError, match=r"prob: unknown key \(known keys here: .*probe"):
        load_field(bad)
    bad.write_text(text.replace("depth_m = 0.5", "depth_m = 5.0"))
    with pytest.raises(ConfigError, match="probe.depth_m must not exceed site.water_depth_m"):
        load_field(bad)
