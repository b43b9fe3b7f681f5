"""The multilevel experiment for large step sets (`eval.experiments.multilevel`)."""
import json
import math

import numpy as np
import pytest

from eval.experiments import multilevel


def test_upsample_puts_four_points_around_each_at_a_quarter_spacing():
    pts = np.random.default_rng(0).random((300, 2))
    kids = multilevel.upsample(pts, seed=1)
    assert kids.shape == (1200, 2) and ((kids >= 0) & (kids < 1)).all()
    d = kids.reshape(300, 4, 2) - pts[:, None, :]
    d -= np.round(d)  # toroidal difference
    r = np.hypot(d[..., 0], d[..., 1])
    np.testing.assert_allclose(r, 0.25 / math.sqrt(1200), rtol=1e-9)  # a quarter of the new spacing
    np.testing.assert_allclose(d.mean(axis=1), 0.0, atol=1e-12)  # centred on the parent
    assert not np.allclose(kids, multilevel.upsample(pts, seed=2))  # orientation per seed


def test_multilevel_command_small(tmp_path):
    rc = multilevel.main(["--sizes", "1024", "--base", "256", "--schedules", "0.1:5", "--out", str(tmp_path)])
    assert rc == 0
    run = json.loads((tmp_path / "multilevel.json").read_text())
    routes = [r["route"] for r in run["rows"]]
    assert routes == ["default", "multilevel T=0.1:5"]
    ml = run["rows"][1]
    assert ml["iterations"][1:] == [5] and ml["n"] == 1024 and 0 <= ml["omega"] and ml["cpu_s"] >= 0
    assert "multilevel T=0.1:5" in (tmp_path / "multilevel.md").read_text()


def test_multilevel_refuses_a_size_that_is_not_base_times_a_power_of_four():
    with pytest.raises(ValueError, match="must be base \\* 4\\^k"):
        multilevel.multilevel(3000, 256, 0, t_start=0.1, max_iterations=2)


@pytest.mark.parametrize("args, msg", [(["--sizes", "3000"], "--sizes: 3000 must be --base (4096) times 4"),
                                       (["--sizes", "4096"], "--sizes: 4096 must be"),
                                       (["--schedules", "0.1"], "--schedules: expected T:M"),
                                       (["--schedules", "2:5"], "--schedules: expected T:M")])
def test_multilevel_command_refuses_bad_options(args, msg, capsys):
    with pytest.raises(SystemExit) as info:
        multilevel.main(args)
    assert info.value.code == 2 and msg in capsys.readouterr().err
