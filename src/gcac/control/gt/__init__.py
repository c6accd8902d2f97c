"""``GT`` and its pieces: the controller (:mod:`.controller`) and each rule it composes,
one module a rule, read in the order a decision uses them.

- :mod:`.calibration`: online response-curve calibration (two probe frames);
- :mod:`.guards`: the clip guard (a frame too clipped to optimise over);
- :mod:`.monitor`: the prediction monitor (re-calibrate when the curve stops predicting);
- :mod:`.trigger`, :mod:`.light_change`: whether anything changed since the last decision;
- :mod:`.space`, :mod:`.objective`, :mod:`.blur`: what is searched and how a candidate scores;
- :mod:`.hold`, :mod:`.clip_cap`, :mod:`.rate_limit`: how a decision becomes a command.

T (:mod:`gcac.control.t`) is GT over a different search space.
"""
from .controller import PRESETS, GTController, quantile_residual

__all__ = ["GTController", "PRESETS", "quantile_residual"]
