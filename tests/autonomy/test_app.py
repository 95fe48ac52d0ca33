"""``osl mission``'s arguments: bad input refused before anything connects."""

from __future__ import annotations

import pytest

from scenarios.cli import main


@pytest.mark.parametrize(("args", "message"), [
    (["--exclusion", "91,0,5"], "latitude must be within ±90"),
    (["--exclusion", "nan,nan,5"], "expected lat,lon,radius_m (3 finite numbers)"),
    (["--exclusion", "40.2,-8.4,0"], "radius must be > 0"),
    (["--exclusion", "40.2,-8.4"], "expected lat,lon,radius_m"),
    (["--timeout", "-1"], "expected a finite number > 0"),
    (["--timeout", "inf"], "expected a finite number > 0"),
    (["--truth", "1,x"], "expected x_m,y_m"),
])
def test_bad_arguments_are_refused_before_connecting(capsys, args, message):
    with pytest.raises(SystemExit) as info:
        main(["mission", "--connect", "udpin://127.0.0.1:9", *args])
    assert info.value.code == 2
    assert message in capsys.readouterr().err


def test_an_unknown_field_file_is_refused(capsys, tmp_path):
    assert main(["mission", "--field", str(tmp_path / "absent.toml")]) == 2
    assert "absent.toml: cannot read" in capsys.readouterr().err
    assert main(["mission", "--field", "atlantis"]) == 2
    assert "unknown field file or scenario 'atlantis'; known: " in capsys.readouterr().err


def test_the_warm_up_loads_the_belief_kernels():
    from autonomy.app.mission import warm_up
    from autonomy.field import load_field
    from scenarios import catalog

    assert warm_up(load_field(catalog.scenario_path("mondego"))) >= 0.0
