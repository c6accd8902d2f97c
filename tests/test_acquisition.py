"""Acquisitions as objects: posterior in, scores out (tested on hand-made posteriors, as
BoTorch tests its acquisitions), and ``maximize`` taking a name or an object."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from gcac import acquisition as A
from gcac.optimize import ACQUISITIONS, maximize


def posterior(var, mean_std):
    return SimpleNamespace(var=np.asarray(var, float), mean_std=np.asarray(mean_std, float))


def test_max_variance_scores_are_the_variance_and_a_copy():
    p = posterior([0.2, 0.9, 0.5], [5.0, -1.0, 0.0])
    s = A.MaxVariance().scores(p)
    np.testing.assert_array_equal(s, [0.2, 0.9, 0.5])
    s[0] = -np.inf                       # the loop masks taken candidates in place
    assert p.var[0] == 0.2


def test_gp_mi_scores_match_the_formula_and_gamma_accumulates_on_choice():
    alpha = 3.0
    acq = A.GPMI(alpha=alpha)
    p = posterior([0.2, 0.9, 0.5], [1.0, -1.0, 0.5])
    np.testing.assert_allclose(acq.scores(p), p.mean_std + math.sqrt(alpha) * np.sqrt(p.var))
    acq.chosen(p, 1)
    acq.chosen(p, 2)
    gamma = 0.9 + 0.5
    assert acq.gamma == pytest.approx(gamma)
    expected = p.mean_std + math.sqrt(alpha) * (np.sqrt(p.var + gamma) - math.sqrt(gamma))
    np.testing.assert_allclose(acq.scores(p), expected)
    acq.reset()
    assert acq.gamma == 0.0


def test_gp_mi_explores_less_as_gamma_grows():
    """With more variance already spent, the mean weighs more: the arg-max moves from the
    most uncertain candidate to the best-looking one."""
    p = posterior([1.0, 0.01], [0.0, 1.0])
    acq = A.GPMI()
    assert int(np.argmax(acq.scores(p))) == 0
    for _ in range(50):
        acq.chosen(p, 0)
    assert int(np.argmax(acq.scores(p))) == 1


@pytest.mark.parametrize("alpha", [0, -1, float("nan"), float("inf"), "2", True])
def test_gp_mi_alpha_is_checked(alpha):
    with pytest.raises(ValueError, match="alpha"):
        A.GPMI(alpha=alpha)


def test_registry_names_objects_and_errors():
    assert ACQUISITIONS == tuple(A.ACQUISITION_METHODS) == ("max_variance", "gp_mi")
    assert isinstance(A.get("gp_mi"), A.GPMI)
    assert A.get("gp_mi", alpha=2.0).alpha == 2.0
    obj = A.MaxVariance()
    assert A.get(obj) is obj
    with pytest.raises(ValueError, match="unknown acquisition 'ucb'; accepted: max_variance, gp_mi"):
        A.get("ucb")
    with pytest.raises(ValueError, match="max_variance"):
        A.get("max_variance", alpha=2.0)


def bump(u, v):
    return -((u - 0.3) ** 2) - 0.5 * (v - 0.7) ** 2


@pytest.mark.parametrize("name, obj", [("max_variance", A.MaxVariance()), ("gp_mi", A.GPMI())])
def test_maximize_takes_a_name_or_an_object_with_the_same_decision(name, obj):
    kw = dict(seeds=[(0.5, 0.5)], n_max=12, var_tol=0.0)
    a, b = maximize(bump, acquisition=name, **kw), maximize(bump, acquisition=obj, **kw)
    assert a.x == b.x and np.array_equal(a.points, b.points)
    again = maximize(bump, acquisition=obj, **kw)     # the object is reset per decision
    assert np.array_equal(again.points, b.points)


def test_maximize_passes_gp_mi_alpha_to_a_named_gp_mi():
    kw = dict(seeds=[(0.5, 0.5)], n_max=10, var_tol=0.0, acquisition="gp_mi")
    a = maximize(bump, gp_mi_alpha=0.5, **kw)
    b = maximize(bump, **{**kw, "acquisition": A.GPMI(alpha=0.5)})
    c = maximize(bump, **kw)
    assert np.array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points)


def test_a_custom_acquisition_object_drives_the_loop():
    """Anything with reset / scores / chosen works: here, always the lowest untaken index."""
    class FirstFree(A.Acquisition):
        def scores(self, posterior):
            return -np.arange(posterior.var.size, dtype=float)

    cand = np.column_stack([np.linspace(0, 1, 5), np.full(5, 0.5)])
    r = maximize(bump, seeds=[((0.5, 0.0), None)], candidates=cand, acquisition=FirstFree(),
                 n_max=4, var_tol=0.0)
    np.testing.assert_array_equal(r.points[1:], cand[:3])
