"""The ``osl`` command as a user types it."""

from __future__ import annotations

import subprocess
import sys

from scenarios import catalog
from scenarios.cli import main


def test_help_runs_as_a_program():
    out = subprocess.run([sys.executable, "-m", "scenarios.cli", "--help"], capture_output=True,
                         text=True, check=True).stdout
    assert "scenarios" in out


def test_scenarios_list(capsys):
    assert main(["scenarios", "list"]) == 0
    out = capsys.readouterr().out
    for sid in ("s1-v2", "s2-v2", "s3-v2", "mondego-v4"):
        assert sid in out


def test_scenarios_show_prints_every_parameter_with_units(capsys):
    assert main(["scenarios", "show", "s3"]) == 0
    out = capsys.readouterr().out
    rows = catalog.describe(catalog.load_scenario("s3"))
    for key, _value, _unit, _doc in rows:
        assert key in out
    assert "m^2/s" in out and "g/m^3" in out and "uS/cm" in out


def test_show_bad_file_reports_file_and_key(tmp_path, capsys):
    text = (catalog.BUILTIN_DIR / "s1.toml").read_text().replace("depth_m = 3.0", "depht_m = 3.0")
    (tmp_path / "s1.toml").write_text(text)
    assert main(["--scenario-dir", str(tmp_path), "scenarios", "show", "s1"]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "s1.toml") in err and "site.water_depht_m: unknown key" in err
