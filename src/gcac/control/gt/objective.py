"""``RenderedMetric``: a candidate's score is the metric of the seed rendered there.

The metric comes from :data:`gcac.metrics.PREPARED_METRIC_METHODS` (the fast paths on
prepared images); a noise-aware one (NEWG) also gets the SNR the sensor model predicts
at the candidate's gain (SPEC 1): the ISO SNR (a function of gain alone, cached), or the
photon SNR from the candidate's exposure and the seed's level.
"""
from __future__ import annotations

import time

import numpy as np

from ... import metrics
from ..._accel import kernels
from ...metrics._filters import SIGMA_H_MIN
from ...metrics.ewg import DEFAULTS as _EWG
from ...metrics.newg import newg_from_terms
from ...noise import IMX174, SensorModel, predict_snr_db
from ...synthesis import exposure_ratio_from
from .._options import check_choice, check_instance, check_int, check_number

__all__ = ["RenderedMetric", "SNR_DEFINITIONS", "UNKNOWN_PIXELS"]

#: Accepted ``snr`` values (SPEC 1).
SNR_DEFINITIONS = ("iso", "photon")
#: Accepted ``unknown_pixels`` values.
UNKNOWN_PIXELS = ("saturated", "excluded")
_CACHE_SIZE = 4096
#: ewg_terms_lut's positional EWG parameters: the SPEC 1 defaults the metrics use.
_EWG_ARGS = (_EWG["bins"], _EWG["window"], _EWG["h_sat"], _EWG["alpha"], _EWG["tau"],
             SIGMA_H_MIN)


class RenderedMetric:
    """Scores renders of a seed with a registered metric.

    Parameters
    ----------
    metric : str
        A name of :data:`gcac.metrics.PREPARED_METRIC_METHODS` ("newg", "ewg").
    sensor : SensorModel, optional
        Noise model of the SNR term (default IMX174-like).
    snr : {"iso", "photon"}
        SNR definition (SPEC 1).
    snr_level : float
        Output level of the ISO SNR, fraction of full scale in (0, 1).
    kappa, snr_ref : float
        NEWG's weights (> 0; SPEC 1).
    threads : int
        Threads of one evaluation (>= 1): 2 runs the local entropy of an 8-bit seed's
        renders in two row bands (numba's thread pool, started when such a metric is
        built; the same values). Default 1. The render path (blurred candidates, 16-bit
        seeds, no numba) runs on one thread either way. numba's pool is process-wide:
        with its ``workqueue`` layer (no OpenMP or TBB) two Python threads may not use it
        at once, and a ``fork`` child of a process that started it must not use it.
    unknown_pixels : {"saturated", "excluded"}
        What a darker render makes of the seed's saturated pixels, whose value it cannot
        know: ``"saturated"`` scores them as flat saturated patches (local entropy 0: the
        saturation penalty; the paper's rule), ``"excluded"`` leaves them and their
        neighbourhoods out of the metric, which then scores the rest of the image
        (:func:`gcac.metrics.ewg.ewg_terms`'s ``unknown``).

    Raises
    ------
    ValueError
        An option outside what is accepted (the message names it).
    """

    def __init__(self, metric: str = "newg", *, sensor=None, snr: str = "iso",
                 snr_level: float = 0.18, kappa: float = 5.0, snr_ref: float = 20.0,
                 threads: int = 1, unknown_pixels: str = "saturated"):
        self.metric = check_choice("metric", metric, metrics.PREPARED_METRIC_METHODS)
        self._fn, self._noise_aware = metrics.PREPARED_METRIC_METHODS[metric]
        self.sensor = IMX174 if check_instance("sensor", sensor, SensorModel,
                                               "a gcac.noise.SensorModel") is None else sensor
        self.snr = check_choice("snr", snr, SNR_DEFINITIONS)
        self.snr_level = check_number("snr_level", snr_level, lo=0, hi=1, lo_open=True,
                                      hi_open=True)
        self.kappa = check_number("kappa", kappa, lo=0, lo_open=True)
        self.snr_ref = check_number("snr_ref", snr_ref, lo=0, lo_open=True)
        self.threads = check_int("threads", threads, lo=1)
        self.unknown_pixels = check_choice("unknown_pixels", unknown_pixels, UNKNOWN_PIXELS)
        if self.threads > 1:
            lut = kernels("gcac.metrics._lut_numba")
            if lut is not None:
                lut.warmup_parallel()         # here, not in the first decision
        self.reset()

    def reset(self) -> None:
        """Empty the SNR cache."""
        self._snr_cache: dict = {}      # ISO SNR by gain (a function of gain alone)

    def scorer(self, seed, t0: float, g0: float, timers: dict, *, blur=None):
        """``score(exposure_us, gain_db) -> metric`` of ``seed`` (captured at ``t0`` us,
        ``g0`` dB) rendered there; adds render and metric time (s) to
        ``timers["synthesis"]`` and ``timers["metric"]``. ``blur``, when given (a
        :class:`~gcac.control.gt.blur.MotionBlur`), blurs each render by the candidate's
        motion first (counted as synthesis time).

        An 8-bit seed whose candidate gets no blur is rendered and scored in one kernel
        call (:func:`gcac.metrics._lut_numba.ewg_terms_lut`, the same values; its time
        counts as metric time) when numba is available."""
        seed_level = None
        if self._noise_aware and self.snr == "photon":
            seed_level = float(np.mean(seed.linear))
        fn, noise_aware = self._fn, self._noise_aware
        lut = (kernels("gcac.metrics._lut_numba") if seed.codes.dtype == np.uint8
               and self.metric in ("newg", "ewg") else None)

        exclude = self.unknown_pixels == "excluded"
        # the kernel's arguments gathered once for the decision's renders of this seed
        terms = lut.LutTerms(seed, *_EWG_ARGS, threads=self.threads) if lut is not None \
            else None

        ratio = exposure_ratio_from(t0, g0)

        def score(exposure_us: float, gain_db: float) -> float:
            ts = time.perf_counter()
            k = ratio(exposure_us, gain_db)
            unknown = seed.unknown(k)
            sharp = blur is None or blur.sharp(exposure_us)
            if terms is not None and sharp and not (exclude and unknown is not None):
                g_t, e_bar = terms(k, unknown)
                value = g_t if not noise_aware else newg_from_terms(
                    g_t, e_bar, self._snr_db(exposure_us, gain_db, t0, g0, seed_level),
                    kappa=self.kappa, snr_ref=self.snr_ref)
                timers["metric"] += time.perf_counter() - ts
                return float(value)
            img, _ = seed.render(exposure_us, gain_db, seed_exposure_us=t0, seed_gain_db=g0)
            if not sharp:
                img = blur.apply(img, exposure_us)
                if exclude and unknown is not None:
                    unknown = blur.spread(unknown, exposure_us)
            masks = {"unknown" if exclude else "saturated": unknown}
            tm = time.perf_counter()
            if noise_aware:
                value = fn(img, self._snr_db(exposure_us, gain_db, t0, g0, seed_level),
                           kappa=self.kappa, snr_ref=self.snr_ref, **masks)
            else:
                value = fn(img, **masks)
            te = time.perf_counter()
            timers["synthesis"] += tm - ts
            timers["metric"] += te - tm
            return float(value)
        return score

    def _snr_db(self, exposure_us, gain_db, t0, g0, seed_level) -> float:
        if self.snr == "photon":
            return predict_snr_db(gain_db, sensor=self.sensor, snr="photon",
                                  exposure_us=exposure_us, seed_exposure_us=t0,
                                  seed_gain_db=g0, seed_level=seed_level)
        snr_db = self._snr_cache.get(gain_db)
        if snr_db is None:
            snr_db = predict_snr_db(gain_db, sensor=self.sensor, level=self.snr_level)
            if len(self._snr_cache) < _CACHE_SIZE:
                self._snr_cache[gain_db] = snr_db
        return snr_db
