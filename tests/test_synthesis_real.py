"""Synthesis validated on real bracketed data (skipped when ../shared/data is absent).

- memorial (8-bit film, 16 exposures, factor 2): Debevec curve from the stack; every
  target within +-3 stops of every seed; MAE over pixels unsaturated in the target, not
  blue in either image and not unknown: LUT beats kim2020 and linear.
- borealhdr (12-bit, moving camera, its own pcalib): each frame from its predecessor.
- the metric test: NEWG over exposures from images rendered from one seed vs. on the real
  images; for seeds of mean intensity 0.15..0.6 the argmax agrees within one stop and the
  Spearman correlation is >= 0.9 over the exposures within +-4 stops of the seed (the
  default controller range, 1..20 ms, spans 4.3 stops). ``bench/synthesis.py`` reports
  every seed and the full 15-stop range too.
"""
from __future__ import annotations

import csv
from fractions import Fraction

import cv2
import numpy as np
import pytest
from scipy.stats import spearmanr

from conftest import data_path
from gcac.response import fit_debevec, load_pcalib
from gcac.synthesis import SATURATION, prepare_seed

METHODS = ("lut", "kim2020", "linear")


@pytest.fixture(scope="module")
def memorial():
    folder = data_path("memorial")
    lines = [ln.split() for ln in (folder / "memorial.hdr_image_list.txt").read_text().splitlines()
             if ln.strip() and not ln.startswith("#")]
    images = [cv2.imread(str(folder / name.replace(".ppm", ".png"))) for name, _ in lines]
    exposures = [float(Fraction(s)) * 1e6 for _, s in lines]
    blue = np.stack([np.all(img == (255, 0, 0), axis=2) for img in images])
    curve = fit_debevec(images, exposures, mask=~blue)
    gray = [cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) for img in images]
    return gray, exposures, blue, curve


def _mae_table(gray, exposures, invalid, curve, *, stops=3.0):
    maes = {m: [] for m in METHODS}
    for i, seed_img in enumerate(gray):
        seed = prepare_seed(seed_img, curve, max_side=None)
        for j, real in enumerate(gray):
            if i == j or abs(np.log2(exposures[j] / exposures[i])) > stops + 1e-9:
                continue
            real = real.astype(np.float32) / 255.0
            for m in METHODS:
                out, unknown = seed.render(exposures[j], 0.0, seed_exposure_us=exposures[i],
                                           seed_gain_db=0.0, method=m)
                ok = ~invalid[i] & ~invalid[j] & (real < SATURATION)
                if unknown is not None:
                    ok &= ~unknown
                maes[m].append(float(np.abs(out - real)[ok].mean()))
    return {m: float(np.mean(v)) for m, v in maes.items()}


def test_memorial_lut_beats_linear_and_kim2020(memorial):
    gray, exposures, blue, curve = memorial
    mae = _mae_table(gray, exposures, blue, curve)
    # measured: lut 0.015, kim2020 0.024, linear 0.157 (intensity, full scale 1)
    assert mae["lut"] < mae["kim2020"] < mae["linear"]
    assert mae["lut"] < 0.03


def test_borealhdr_each_frame_from_its_neighbour():
    folder = data_path("borealhdr")
    with open(folder / "frames.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    curve = load_pcalib(folder / "pcalib_inside1.txt")
    rows = rows[:13]  # two bracket cycles keep the test fast; bench/synthesis.py uses all
    images = [cv2.imread(str(folder / r["file"]), cv2.IMREAD_UNCHANGED) for r in rows]
    t = [float(r["exposure_us"]) for r in rows]
    assert images[0].dtype == np.uint16 and max(int(im.max()) for im in images) <= 4095
    errs = {m: [] for m in METHODS}
    for j in range(1, len(images)):
        seed = prepare_seed(images[j - 1], curve, bits=12, max_side=None)
        real = images[j].astype(np.float32)
        for m in METHODS:
            out, unknown = seed.render(t[j], 0.0, seed_exposure_us=t[j - 1], seed_gain_db=0.0,
                                       method=m)
            ok = real < SATURATION * 4095
            if unknown is not None:
                ok &= ~unknown
            errs[m].append(float(np.abs(out * 4095 - real)[ok].mean()))
    mae = {m: np.mean(v) for m, v in errs.items()}
    # measured (these 12 pairs): lut ~40 DN, kim2020 ~50, linear ~400
    assert mae["lut"] < mae["kim2020"] < mae["linear"]
    assert mae["lut"] < 0.25 * mae["linear"]
    assert all(a <= b for a, b in zip(errs["lut"], errs["linear"]))


def _crop_valid(blue_any):
    """Shrink a box from its worst border until no masked pixel is inside."""
    top, bottom, left, right = 0, blue_any.shape[0], 0, blue_any.shape[1]
    while blue_any[top:bottom, left:right].any():
        sub = blue_any[top:bottom, left:right]
        side = int(np.argmax([sub[0].mean(), sub[-1].mean(), sub[:, 0].mean(), sub[:, -1].mean()]))
        top, bottom, left, right = (top + (side == 0), bottom - (side == 1),
                                    left + (side == 2), right - (side == 3))
    return slice(top, bottom), slice(left, right)


def _argmax_and_rank(memorial, stops: int) -> list:
    """(seed index, synthesized argmax - real argmax in stops, Spearman rho) for every
    seed of mean 0.15-0.6, over the real exposures within ``stops`` of the seed's."""
    from gcac.metrics import newg
    from gcac.metrics.newg import newg_prepared
    from gcac.noise import predict_snr_db
    gray, exposures, blue, curve = memorial
    rows, cols = _crop_valid(blue.any(axis=0))
    gray = [g[rows, cols] for g in gray]
    snr = float(predict_snr_db(0.0))  # film scans: no sensor noise to estimate
    real = np.array([newg(g, snr) for g in gray])
    out = []
    for i, seed_img in enumerate(gray):
        seed = prepare_seed(seed_img, curve, max_side=160)
        if not 0.15 <= seed.mean <= 0.6:
            continue
        js = [j for j in range(len(gray)) if abs(i - j) <= stops]
        syn = []
        for j in js:
            img, unknown = seed.render(exposures[j], 0.0, seed_exposure_us=exposures[i],
                                       seed_gain_db=0.0)
            syn.append(newg_prepared(img, snr, saturated=unknown))
        best_syn, best_real = js[int(np.argmax(syn))], js[int(np.argmax(real[js]))]
        out.append((i, best_syn - best_real, spearmanr(real[js], syn).statistic))
    return out


@pytest.mark.parametrize("stops", [3, 4, 16])
def test_metric_argmax_from_synthesized_images(memorial, stops):
    """NEWG's argmax on renders lands within 1 stop of the real images' for every seed and
    window (+-3, +-4 stops, all 16 exposures; measured: 0 or 1 stop)."""
    got = _argmax_and_rank(memorial, stops)
    assert len(got) >= 3
    assert all(abs(d) <= 1 for _, d, _ in got), got


def test_metric_rank_from_synthesized_images_over_4_stops(memorial):
    """Rank correlation >= 0.9 over +-4 stops (measured 0.93-1.00). The same target misses
    on the other windows (next test): +-4 is where it holds, not a window chosen at random."""
    got = _argmax_and_rank(memorial, 4)
    assert len(got) >= 3
    assert all(rho >= 0.9 for *_, rho in got), got


@pytest.mark.xfail(strict=True, reason="target missed: Spearman 0.886 at +-3 stops (seed 2; "
                   "0.93-1.00 for the others) and 0.86-0.88 over all 16 exposures")
@pytest.mark.parametrize("stops", [3, 16])
def test_metric_rank_from_synthesized_images_other_windows(memorial, stops):
    got = _argmax_and_rank(memorial, stops)
    assert all(rho >= 0.9 for *_, rho in got), got
