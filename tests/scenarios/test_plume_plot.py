"""``osl plume``: the pictures are written, and the maps behind them make sense."""

from __future__ import annotations

import numpy as np

from scenarios import catalog, plume_plot
from scenarios.cli import main


def test_plume_command_writes_a_png(tmp_path, capsys):
    out = tmp_path / "pictures" / "plume.png"
    assert main(["plume", "--scenario", "mondego", "--seconds", "4", "--resolution", "2", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(out) in capsys.readouterr().out


def test_plume_command_refuses_bad_arguments(tmp_path, capsys):
    assert main(["plume", "--seconds", "0.5", "--out", str(tmp_path / "p.png")]) == 2
    assert "--seconds must be at least 1" in capsys.readouterr().err
    assert main(["plume", "--scenario", "nowhere", "--out", str(tmp_path / "p.png")]) == 2
    assert "unknown scenario 'nowhere'" in capsys.readouterr().err
    assert not (tmp_path / "p.png").exists()


def test_maps_and_axis_profile():
    s1 = catalog.load_scenario("s1")
    maps = plume_plot.simulate(s1, seed=1, seconds=30.0, resolution_m=1.0)
    assert maps.snapshot.shape == maps.mean.shape == (81, 201)
    assert ((maps.detect_fraction >= 0) & (maps.detect_fraction <= 1)).all()
    dist, mean, frac = plume_plot.axis_profile(maps)
    assert dist[0] == 0.0 and dist[-1] == 140.0  # from the source downstream to the west edge
    near, far = np.searchsorted(dist, 20.0), np.searchsorted(dist, 80.0)
    assert mean[near] > s1.search.tau_d_gpm3 and mean[near] > 2 * mean[far]  # the axis dilutes downstream
    assert frac[near] > 0.9
    i, j = np.searchsorted(maps.x_m, s1.start.x_m), np.searchsorted(maps.y_m, s1.start.y_m)
    assert maps.detect_fraction[j, i] < 0.25  # the start, off the axis (30 one-second samples only)
    snapshot_only = plume_plot.simulate(s1, seed=1, seconds=30.0, average=False, resolution_m=1.0)
    np.testing.assert_array_equal(snapshot_only.snapshot, maps.snapshot)  # same seed, same plume
    assert snapshot_only.mean is None
