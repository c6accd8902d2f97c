"""gcac.evaluate.fidelity: tracking quality at each metric's optimum."""
from __future__ import annotations

import numpy as np
import pytest

from gcac.evaluate.fidelity import BASELINES, fidelity


@pytest.fixture(scope="module")
def grid():
    return fidelity("office", n_exposure=3, n_gain=2, n_pairs=1, width=160, height=120)


def test_shapes_and_ranges(grid):
    assert grid.inliers.shape == grid.failures.shape == grid.motion_error_px.shape == (2, 3)
    assert np.all(grid.inliers >= 0) and np.all((grid.failures >= 0) & (grid.failures <= 1))
    for key in ("g_t", "e_bar", "level", "mean") + BASELINES:
        assert grid.pieces[key].shape == (2, 3)
        assert np.all(np.isfinite(grid.pieces[key]))
    assert grid.best[2] == np.max(grid.inliers) > 0


@pytest.mark.parametrize("metric,opts", [("ewg", {}), ("newg", {}),
                                         ("newg", {"snr": "photon", "kappa": 2.0}),
                                         ("newg", {"snr_level": 0.3, "kappa": 20.0}),
                                         ("shim2014", {}), ("zhang2017", {}),
                                         ("mean_intensity", {})])
def test_fractions_in_unit_interval(grid, metric, opts):
    s = grid.score(metric, **opts)
    assert 0.0 <= s.fraction <= 1.0
    assert s.exposure_us in grid.exposure_us and s.gain_db in grid.gain_db
    i, j = list(grid.gain_db).index(s.gain_db), list(grid.exposure_us).index(s.exposure_us)
    assert s.inliers == grid.inliers[i, j]


def test_score_of_the_tracking_grid_itself_is_one(grid):
    assert grid.score(grid.inliers).fraction == 1.0
    assert grid.score(-grid.inliers).fraction == pytest.approx(
        np.min(grid.inliers) / np.max(grid.inliers))


def test_newg_pieces(grid):
    ewg = grid.metric_grid("ewg")
    # kappa -> infinity leaves EWG; the iso SNR falls with gain, so at fixed exposure the
    # penalty grows with gain
    np.testing.assert_allclose(grid.metric_grid("newg", kappa=1e12), ewg, rtol=1e-9, atol=1e-12)
    pen = grid.metric_grid("newg", kappa=1.0) - ewg
    assert np.all(np.diff(pen / grid.pieces["e_bar"], axis=0) < 0)
    np.testing.assert_array_equal(grid.metric_grid("mean_intensity"),
                                  -grid.pieces["mean_intensity"])


def test_bad_input(grid):
    with pytest.raises(ValueError, match="metric"):
        grid.metric_grid("entropy")
    with pytest.raises(ValueError, match="snr"):
        grid.metric_grid("newg", snr="bogus")
    with pytest.raises(ValueError, match="kappa"):
        grid.metric_grid("newg", kappa=0.0)
    with pytest.raises(ValueError, match="shape"):
        grid.score(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="n_pairs"):
        fidelity("static", n_pairs=0)


def test_newg_optimum_tracks_and_its_opposite_does_not(grid):
    """Not only shapes: on this office grid (1-20 ms x 0/12 dB, 160x120, noise seed of the
    fidelity default) NEWG's best setting is the tracking-best one (measured fraction 1.0:
    10.5 ms, 0 dB, 157 inliers) and NEWG's worst setting tracks badly (measured 0.0), while
    mean intensity's choice (1 ms, 12 dB) gets 0.43."""
    assert grid.score("newg").fraction >= 0.9
    assert grid.score(-grid.metric_grid("newg")).fraction <= 0.5
    assert grid.score("mean_intensity").fraction < grid.score("newg").fraction
