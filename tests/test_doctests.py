"""The docstring examples of the main entry points run (and pass) with the test suite."""
import doctest
import importlib

import pytest

MODULES = ["gcac.optimize", "gcac.acquisition", "gcac._registry", "gcac.synthesis",
           "gcac.metrics.newg", "gcac.gp.model", "gcac.control.gt.light_change",
           "gcac.evaluate.bench", "gcac.control.camera_ae"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_pass(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0


def test_examples_cover_the_main_entry_points():
    from gcac.gp import GaussianProcess
    from gcac.metrics.newg import newg
    from gcac.optimize import maximize
    from gcac.synthesis import prepare_seed
    for fn in (maximize, prepare_seed, newg, GaussianProcess):
        assert ">>>" in (fn.__doc__ or ""), fn.__name__
