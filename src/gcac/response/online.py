"""The paper's online response fit: two real frames at two settings, a 1-2 parameter curve.

Two frames of one scene, ``a`` at exposure ratio 1 and ``b`` at ``k = (t_b / t_a)
10^((g_b - g_a) / 20)``, give pixel pairs ``(I_a, I_b)`` that obey
``f^-1(I_b) = k f^-1(I_a)``. A curve with few parameters is fitted to the pairs that are
neither black nor saturated in either frame, minimising the intensity residuals in both
directions, ``I_b - f(k f^-1(I_a))`` and ``I_a - f(f^-1(I_b) / k)``:

- ``model="gamma"``: ``f(x) = x^(1/gamma)`` (one parameter). Then ``I_b = k^(1/gamma) I_a``
  exactly, so ``gamma = ln k / ln rho`` with ``rho`` the least-squares slope of ``I_b`` on
  ``I_a`` (of ``I_a`` on ``I_b`` for the reverse direction, combined geometrically).
- ``model="gamma_black"``: ``f(x) = b + (1 - b) x^(1/gamma)`` (two parameters: a black
  level ``b``, as film base or a sensor pedestal, and gamma). Then
  ``I_b - b = rho (I_a - b)``: a straight line ``I_b = rho I_a + c``, fitted by orthogonal
  regression (symmetric in the two frames), ``b = c / (1 - rho)``.
- ``model="emor"`` / ``"emor2"``: the EMoR mean curve plus its first one / two basis
  curves (Grossberg & Nayar), needs ``basis=`` (:func:`gcac.response.io.load_emor` of
  ``emor.txt``), fitted with ``scipy.optimize.least_squares``.

Intensities are paired by quantile by default (:func:`pixel_pairs`), so the camera may
move a little between the two frames.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from .._image import downsample, prepare
from ..types import check_exposure_us, check_gain_db
from .curve import ResponseCurve
from .io import EmorBasis

__all__ = ["fit_online", "MODELS", "pixel_pairs"]

MODELS = ("gamma", "gamma_black", "emor", "emor2")


def pixel_pairs(image_a, image_b, *, bits=None, max_side: int | None = 320,
                low: float = 0.02, high: float = 1.0 - 2.0 / 255.0, pairing: str = "quantile",
                n_quantiles: int = 256):
    """Gray float intensity pairs ``(I_a, I_b)`` usable for a fit, each of shape (n,).

    ``pairing="quantile"`` (default) pairs the two frames' intensity *quantiles* (the
    comparametric relation holds between the cumulative histograms of one scene,
    Grossberg & Nayar 2003): insensitive to camera motion between the frames and free of
    the selection bias of per-pixel pairs when one frame is mostly saturated (choosing
    the pixels unsaturated in the bright frame picks those where noise or motion made
    it dark). ``pairing="pixel"`` pairs co-located pixels (a static scene only).

    Raises
    ------
    ValueError
        Bad images, different sizes, an unknown pairing, or too few usable pairs
        (50 pixels, or 8 quantiles).
    """
    if pairing not in ("quantile", "pixel"):
        raise ValueError(f'pairing must be "quantile" or "pixel", got {pairing!r}')
    a = prepare(image_a, bits=bits, max_side=None, name="image_a")
    b = prepare(image_b, bits=bits, max_side=None, name="image_b")
    if a.shape != b.shape:
        raise ValueError(f"image_a is {a.shape[1]}x{a.shape[0]} but image_b is "
                         f"{b.shape[1]}x{b.shape[0]}: the two frames must have one size")
    a, b = downsample(a, max_side).ravel(), downsample(b, max_side).ravel()
    if pairing == "quantile":
        levels = np.linspace(0.0, 1.0, n_quantiles + 2)[1:-1]
        a, b = np.quantile(a, levels), np.quantile(b, levels)
        need = 8
    else:
        need = 50
    ok = (a > low) & (a < high) & (b > low) & (b < high)
    if ok.sum() < need:
        raise ValueError(f"only {int(ok.sum())} {pairing} pairs are neither black (<= {low:g}) "
                         f"nor saturated (>= {high:.4f}) in both frames; need >= {need}")
    return a[ok].astype(float), b[ok].astype(float)


def _fit_gamma(a, b, k):
    rho_ab = float(a @ b / (a @ a))   # I_b ~ rho I_a
    rho_ba = float(a @ b / (b @ b))   # I_a ~ I_b / rho
    rho = math.sqrt(rho_ab / rho_ba)
    _check_rho(rho, k)
    gamma = math.log(k) / math.log(rho)
    if not 0.05 <= gamma <= 20:
        raise ValueError(f"fitted gamma {gamma:.3g} is implausible (accepted 0.05..20)")
    return ResponseCurve.gamma(gamma)


def _check_rho(rho, k):
    if not (rho > 0) or abs(math.log(rho)) < 1e-6 or (rho > 1) != (k > 1):
        raise ValueError(f"the frames do not brighten with exposure as expected (intensity "
                         f"ratio {rho:.4f} for exposure ratio {k:.4f}); are they of one scene?")


def _fit_gamma_black(a, b, k, *, n: int = 1024):
    ma, mb = a.mean(), b.mean()
    da, db = a - ma, b - mb
    saa, sbb, sab = da @ da, db @ db, da @ db
    # orthogonal (total least squares) slope of b on a
    rho = (sbb - saa + math.sqrt((sbb - saa) ** 2 + 4 * sab ** 2)) / (2 * sab) if sab else 0.0
    _check_rho(rho, k)
    black = (mb - rho * ma) / (1.0 - rho)
    if not -0.05 <= black < 0.5:
        raise ValueError(f"fitted black level {black:.3g} is implausible (accepted -0.05..0.5)")
    black = max(black, 0.0)
    gamma = math.log(k) / math.log(rho)
    if not 0.05 <= gamma <= 20:
        raise ValueError(f"fitted gamma {gamma:.3g} is implausible (accepted 0.05..20)")
    x = np.linspace(0.0, 1.0, n)
    return ResponseCurve(x, black + (1.0 - black) * x ** (1.0 / gamma),
                         name=f"gamma{gamma:.4g}+black{black:.3g}-online")


def _fit_emor(a, b, k, basis: EmorBasis, n_coef: int):
    if not isinstance(basis, EmorBasis) or basis.inverse:
        raise ValueError("model='emor' needs basis=load_emor('emor.txt') (the forward EMoR model)")
    rng = np.random.default_rng(0)
    if a.size > 4000:
        pick = rng.choice(a.size, 4000, replace=False)
        a, b = a[pick], b[pick]

    def residual(c):
        try:
            curve = basis.curve(c)
        except ValueError:
            return np.full(2 * a.size, 1.0)
        rb = b - curve.f(k * curve.inverse(a))
        ra = a - curve.f(curve.inverse(b) / k)
        return np.concatenate([rb, ra])

    sol = least_squares(residual, np.zeros(n_coef), diff_step=1e-3, x_scale=1.0)
    return basis.curve(sol.x, name=f"emor{n_coef}-online")


def fit_online(image_a, exposure_a_us, image_b, exposure_b_us, *, gain_a_db: float = 0.0,
               gain_b_db: float = 0.0, bits: int = 8, model: str = "gamma",
               basis: EmorBasis | None = None, max_side: int | None = 320,
               pairing: str = "quantile") -> ResponseCurve:
    """Fit a one- or two-parameter response curve to two frames at two settings.

    Parameters
    ----------
    image_a, image_b : ndarray of shape (H, W) or (H, W, 3)
        Two frames of one scene (uint8, uint16 with ``bits``, or float in [0, 1]).
    exposure_a_us, exposure_b_us : float
        Their exposure times, microseconds (> 0).
    gain_a_db, gain_b_db : float
        Their gains, dB of amplitude.
    bits : int
        Significant bits of uint16 frames.
    model : {"gamma", "gamma_black", "emor", "emor2"}
    basis : EmorBasis, optional
        The EMoR model, required for ``"emor"`` / ``"emor2"``.
    max_side : int or None
        Frames are area-downsampled to this longer side first (speed, and it averages
        out noise and small motion).

    Returns
    -------
    ResponseCurve

    Raises
    ------
    ValueError
        Unknown model, equal settings (``k = 1`` carries no information), bad or
        mismatched images, too few usable pixels, an implausible fit.
    """
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; accepted: {', '.join(MODELS)}")
    check_exposure_us("exposure_a_us", exposure_a_us)
    check_exposure_us("exposure_b_us", exposure_b_us)
    check_gain_db("gain_a_db", gain_a_db)
    check_gain_db("gain_b_db", gain_b_db)
    with np.errstate(over="ignore"):
        k = exposure_b_us / exposure_a_us * float(np.power(10.0, (gain_b_db - gain_a_db) / 20.0))
    if not (math.isfinite(k) and k > 0) or abs(math.log(k)) < 1e-3:
        raise ValueError(f"the two frames have (almost) the same exposure x gain (ratio {k:g}); "
                         "an online fit needs two different settings")
    a, b = pixel_pairs(image_a, image_b, bits=bits, max_side=max_side, pairing=pairing)
    if model == "gamma":
        curve = _fit_gamma(a, b, k)
        curve.name = f"{curve.name}-online"
        return curve
    if model == "gamma_black":
        return _fit_gamma_black(a, b, k)
    return _fit_emor(a, b, k, basis, 1 if model == "emor" else 2)
