"""One registry pattern: a public ``*_METHODS`` mapping per family and one validating
dispatcher (:func:`gcac._registry.validate_method`) behind every ``get``."""
import numpy as np
import pytest

from gcac import acquisition, control, metrics, scenes, synthesis
from gcac._registry import validate_method
from gcac.response import ResponseCurve, debevec


def test_validate_method_exact_case_insensitive_and_errors():
    assert validate_method("gt", ("GT", "T"), "controller", ignore_case=True) == "GT"
    with pytest.raises(ValueError, match="unknown controller 'gt'; accepted: GT, T"):
        validate_method("gt", ("GT", "T"), "controller")
    for bad in (None, 3, ["GT"]):
        with pytest.raises(ValueError, match="unknown controller"):
            validate_method(bad, ("GT", "T"), "controller", ignore_case=True)


@pytest.mark.parametrize("mapping, names", [
    (metrics.METRIC_METHODS, metrics.names()),
    (control.CONTROLLER_METHODS, control.names()),
    (scenes.SCENE_METHODS, scenes.names()),
    (acquisition.ACQUISITION_METHODS, ("max_variance", "gp_mi")),
    (synthesis.SYNTHESIS_METHODS, synthesis.METHODS),
    (debevec.DEBEVEC_METHODS, debevec.METHODS),
])
def test_each_family_lists_its_mapping(mapping, names):
    assert set(mapping) == set(names)


@pytest.mark.parametrize("call, what", [
    (lambda: metrics.get("nope"), "unknown metric 'nope'; accepted: newg"),
    (lambda: control.get("nope"), "unknown controller 'nope'; accepted: GT"),
    (lambda: scenes.get("nope"), "unknown scene 'nope'; accepted: .*corridor.*entrance.*radiance map"),
    (lambda: acquisition.get("nope"), "unknown acquisition 'nope'; accepted: max_variance"),
    (lambda: synthesis.render(np.zeros((4, 4), np.uint8), 1000, 0, 2000, 0,
                              ResponseCurve.linear(), method="nope"),
     "unknown synthesis method 'nope'; accepted: lut"),
    (lambda: debevec.fit_debevec([np.zeros((4, 4), np.uint8)] * 2, [1000, 2000],
                                 method="nope"), "unknown method 'nope'; accepted: auto"),
])
def test_every_dispatcher_names_the_family_and_what_is_accepted(call, what):
    with pytest.raises(ValueError, match=what):
        call()


def test_dispatchers_return_the_registered_implementations():
    assert metrics.get("newg") is metrics.METRIC_METHODS["newg"]
    assert not metrics.higher_is_better("mean_intensity") and metrics.higher_is_better("ewg")
    assert type(control.get("gt")).__name__ == "GTController"          # case-insensitive
    assert control.controller_class("T").__name__ == "TController"
    seed = synthesis.prepare_seed(np.full((4, 4), 60, np.uint8), ResponseCurve.linear())
    for name in synthesis.SYNTHESIS_METHODS:
        out, _ = seed.render(2000.0, 0.0, seed_exposure_us=1000.0, seed_gain_db=0.0, method=name)
        assert out.shape == (4, 4) and float(out[0, 0]) == pytest.approx(120 / 255, abs=0.01)
