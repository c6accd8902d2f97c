"""Benchmark the image-quality metrics: gcac vs a plain reference of the same formula.

    python bench/metrics.py [--repeat 200] [--out bench/results/metrics.md]

Times (median of repeats, one thread, all in one run):
- ``newg`` on a 640x480 uint8 frame (working size 320x240), with a given SNR and with
  the SNR estimated from the frame (Immerkaer at full resolution);
- ``newg_prepared`` on a 160x120 float32 gray image (the controller's fast path) and the
  public ``newg`` on a 160x120 uint8 frame;
- gcac's two paths in the same process: the numba kernels (``gcac[fast]``, the default
  when numba is importable) and the OpenCV path (``GCAC_NO_NUMBA=1``, switched per call);
- the pieces: gradient energy, local entropy (gcac's numba fixed-point sliding
  histogram, gcac's OpenCV one-call packed box filter, a per-bin loop of OpenCV box
  filters, a float two-row numba scratch kernel);
- the SNR estimate at 640x480 (``estimate_snr_db``) against a plain implementation
  (``np.quantile`` over a masked copy, repeated checks), kept here;
- the reference: the same formula written plainly with ``skimage.filters.rank.entropy``
  and ``skimage.filters.sobel`` (float64, scipy's Gaussian pdf).

It also checks that gcac and the reference agree, and reports where EWG and NEWG peak
over the real Memorial Church exposure stack (../shared/data/memorial).
Writes bench/results/metrics.md.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from contextlib import contextmanager
from fractions import Fraction
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import DATA, ROOT, machine, median_time_s, one_thread  # noqa: E402

one_thread()

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import scipy.stats  # noqa: E402
import skimage.filters  # noqa: E402
import skimage.filters.rank  # noqa: E402

import gcac.metrics as M  # noqa: E402
from gcac._image import prepare  # noqa: E402
from gcac import noise as N  # noqa: E402
from gcac._image import check_image, full_scale, to_float, to_gray  # noqa: E402
from gcac.metrics._filters import (_local_entropy_cv, _tables, gradient_energy,  # noqa: E402
                                   local_entropy, numba_kernels, quantize)
from gcac.metrics.newg import newg_prepared  # noqa: E402

SNR_DB = 25.0


# ------------------------------------------------------------------ reference (plain)

def reference_newg(gray: np.ndarray, snr_db: float, *, kappa=5.0, snr_ref=20.0,
                   bins=32, window=5, h_sat=0.05, alpha=16.0, tau=4.0,
                   saturated=None) -> float:
    """SPEC 1 NEWG written plainly: skimage rank entropy + skimage Sobel, float64.

    ``skimage.filters.sobel`` returns ``sqrt((S_h^2 + S_v^2) / 2)`` with kernels
    normalised by 4 (a ramp ``a x`` gives ``S_v = 2a``), so ``e = sobel^2 / 2`` is
    SPEC's ``(Sobel/8)^2`` sum. rank.entropy counts only in-image pixels at the border
    (gcac reflects), so the two differ in a 2-pixel frame. ``saturated`` (bool) forces
    H = 0 there, as gcac's fast path.
    """
    g = gray.astype(np.float64)
    e = skimage.filters.sobel(g) ** 2 / 2.0
    q = np.minimum(np.floor(g * bins), bins - 1).astype(np.uint8)
    h = skimage.filters.rank.entropy(q, np.ones((window, window), bool)) / math.log2(
        min(window * window, bins))
    if saturated is not None:
        h[saturated] = 0.0
    mu, sd = h.mean(), h.std()
    w = np.full(h.shape, 1.0 / h.size) if sd < 1e-6 else scipy.stats.norm.pdf(h, mu, sd)
    w = w / w.sum()
    pi = 2.0 / (1.0 + np.exp(-(alpha * h - tau))) - 1.0
    m = h < h_sat
    e_bar = e.mean()
    g_t = np.sum(w * e) + np.sum(pi * m * w) * e_bar
    return float(g_t - (1.0 - snr_db / snr_ref) * e_bar / kappa)


# ------------------------------------------------------------------ alternatives

def entropy_per_bin(gray, bins=32, window=5):
    """One OpenCV box filter per occupied bin (the SPEC's description, looped)."""
    _, plogp = _tables(bins, window)
    q = quantize(gray, bins)
    out = np.zeros(gray.shape, np.float32)
    for b in np.flatnonzero(np.bincount(q.ravel(), minlength=bins)):
        ind = (q == b).view(np.uint8)
        cnt = cv2.boxFilter(ind, -1, (window, window), normalize=False,
                            borderType=cv2.BORDER_REFLECT)
        out += cv2.LUT(cnt, plogp)
    return out


def numba_entropy():
    """A float two-row numba scratch kernel (an alternative to gcac's own), or None."""
    try:
        import numba
    except ImportError:
        return None

    @numba.njit(cache=False, nogil=True, boundscheck=False)
    def kernel(qp, h, w, r, up, down, out, scale, offset):
        # qp: bin indices padded by r (reflect). Slide a histogram along rows y0 and y1
        # together (two independent dependency chains: ~1.4x faster than one row) and
        # keep S = sum_b c_b log2 c_b up to date from per-count increments; branchless
        # (a branch on "leaving bin == entering bin" mispredicts and is slower).
        ww = 2 * r + 1
        ha = np.zeros(256, np.int32)
        hb = np.zeros(256, np.int32)
        for y0 in range(0, h, 2):
            y1 = min(y0 + 1, h - 1)
            ha[:] = 0
            hb[:] = 0
            sa = 0.0
            sb = 0.0
            for dy in range(ww):
                for dx in range(ww):
                    b = qp[y0 + dy, dx]
                    sa += up[ha[b]]
                    ha[b] += 1
                    c = qp[y1 + dy, dx]
                    sb += up[hb[c]]
                    hb[c] += 1
            out[y0, 0] = offset - sa * scale
            out[y1, 0] = offset - sb * scale
            for x in range(1, w):
                for dy in range(ww):
                    b = qp[y0 + dy, x - 1]
                    sa += down[ha[b]]
                    ha[b] -= 1
                    c = qp[y1 + dy, x - 1]
                    sb += down[hb[c]]
                    hb[c] -= 1
                    b = qp[y0 + dy, x + ww - 1]
                    sa += up[ha[b]]
                    ha[b] += 1
                    c = qp[y1 + dy, x + ww - 1]
                    sb += up[hb[c]]
                    hb[c] += 1
                out[y0, x] = offset - sa * scale
                out[y1, x] = offset - sb * scale
        return out

    clogc = np.array([c * math.log2(c) if c else 0.0 for c in range(258)])
    up = np.diff(clogc)  # count c -> c + 1
    down = np.concatenate([[0.0], clogc[:-2] - clogc[1:-1]])  # count c -> c - 1

    def local_entropy_numba(gray, bins=32, window=5):
        r, n = window // 2, window * window
        norm = 1.0 / math.log2(min(n, bins))
        qp = cv2.copyMakeBorder(quantize(gray, bins), r, r, r, r, cv2.BORDER_REFLECT)
        out = np.empty(gray.shape, np.float32)
        return kernel(qp, gray.shape[0], gray.shape[1], r, up, down, out, norm / n,
                      math.log2(n) * norm)

    return local_entropy_numba


@contextmanager
def opencv_path():
    """Force gcac's OpenCV path (GCAC_NO_NUMBA=1 is read on every call)."""
    old = os.environ.get("GCAC_NO_NUMBA")
    os.environ["GCAC_NO_NUMBA"] = "1"
    try:
        yield
    finally:
        if old is None:
            del os.environ["GCAC_NO_NUMBA"]
        else:
            os.environ["GCAC_NO_NUMBA"] = old


def plain_estimate_snr_db(image, bits=None):
    """A straightforward NumPy version of gcac.noise.estimate_snr_db (the timing reference)."""
    def noise(image, bits=None, exclude_strongest=0.10):
        img = check_image(image, bits=bits)
        gray = to_float(to_gray(img), bits)
        resp = np.abs(cv2.filter2D(gray, cv2.CV_32F, N._IMMERKAER,
                                   borderType=cv2.BORDER_REFLECT))
        fs = full_scale(img.dtype, bits)
        lo, hi = (0.5 / fs if fs > 1 else 1e-6), 1.0 - 2.0 / 255.0
        clipped = ((gray <= lo) | (gray >= hi)).astype(np.uint8)
        usable = cv2.dilate(clipped, np.ones((3, 3), np.uint8)) == 0
        usable[0, :] = usable[-1, :] = usable[:, 0] = usable[:, -1] = False
        if exclude_strongest > 0 and usable.any():
            gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
            gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)
            mag = gx * gx + gy * gy
            usable &= mag <= np.quantile(mag[usable], 1.0 - exclude_strongest)
        n = int(usable.sum())
        return 0.0 if n == 0 else float(
            math.sqrt(math.pi / 2.0) / (6.0 * n) * resp[usable].sum(dtype=np.float64))

    img = check_image(image, bits=bits)
    sigma = noise(img, bits=bits)
    gray = to_float(to_gray(img), bits)
    inside = (gray > 0.0) & (gray < 1.0 - 2.0 / 255.0)
    mean = float(gray[inside].mean()) if np.any(inside) else float(gray.mean())
    return N.predict_snr_db(N.gain_db_from_noise(sigma, mean), snr="iso", level=0.18)


# ------------------------------------------------------------------ data

def test_frame():
    """A 640x480 uint8 frame: the blue-free middle of a real Memorial exposure, or synthetic."""
    path = DATA / "memorial" / "memorial0066.png"
    if path.exists():
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)[40:740, 10:500]
        return cv2.resize(img, (640, 480), interpolation=cv2.INTER_AREA), str(
            path.relative_to(DATA.parent)) + " (1 s), rows 40:740, cols 10:500, resized"
    rng = np.random.default_rng(0)
    t = cv2.GaussianBlur(rng.random((480, 640)).astype(np.float32), (0, 0), 3.0)
    t = (t - t.min()) / (t.max() - t.min())
    return (255 * t).astype(np.uint8), "synthetic blurred noise (memorial data absent)"


def memorial_peaks():
    folder = DATA / "memorial"
    if not folder.exists():
        return None
    rows = [ln.split() for ln in (folder / "memorial.hdr_image_list.txt").read_text()
            .splitlines() if ln.strip() and not ln.startswith("#")]
    listing = [(n.replace(".ppm", ".png"), float(Fraction(s))) for n, s in rows]
    sys.path.insert(0, str(ROOT / "tests"))
    from test_metrics_memorial import blue_free_crop
    images = [cv2.imread(str(folder / n), cv2.IMREAD_UNCHANGED) for n, _ in listing]
    t, b, l, r = blue_free_crop(images)
    crops = [np.ascontiguousarray(im[t:b, l:r]) for im in images]
    table = {name: [M.get(name)(c) for c in crops] for name in M.names()}
    return listing, (t, b, l, r), table


# ------------------------------------------------------------------ main

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "metrics.md"))
    args = ap.parse_args(argv)
    rep = args.repeat

    frame640, source = test_frame()
    gray320 = prepare(frame640, max_side=320)
    frame160 = cv2.resize(frame640, (160, 120), interpolation=cv2.INTER_AREA)
    gray160 = prepare(frame160)

    def t_ms(fn, repeat=rep):
        # min over 3 rounds of the median: robust to bursts of load from other jobs on a
        # shared machine, applied alike to gcac and the reference
        return 1e3 * min(median_time_s(fn, repeat=max(3, repeat // 3), warmup=5)
                         for _ in range(3))

    have_numba = numba_kernels() is not None  # compile / load the cache before timing
    ent_nb = numba_entropy()
    rows = []  # (what, size, gcac ms, reference ms)
    ref160 = t_ms(lambda: reference_newg(gray160, SNR_DB), max(20, rep // 4))
    ref320 = t_ms(lambda: reference_newg(gray320, SNR_DB), max(10, rep // 10))
    ref640 = t_ms(lambda: reference_newg(prepare(frame640, max_side=320), SNR_DB),
                  max(10, rep // 10))
    calls = [("newg_prepared(gray float32, snr_db)", "160x120",
              lambda: newg_prepared(gray160, SNR_DB), ref160, rep),
             ("newg(uint8, snr_db)", "160x120", lambda: M.newg(frame160, SNR_DB), ref160, rep),
             ("newg_prepared(gray float32, snr_db)", "320x240",
              lambda: newg_prepared(gray320, SNR_DB), ref320, rep // 2),
             ("newg(uint8, snr_db), working size 320", "640x480",
              lambda: M.newg(frame640, SNR_DB), ref640, rep // 2),
             ("newg(uint8), SNR estimated at 640x480", "640x480",
              lambda: M.newg(frame640), ref640, max(20, rep // 4)),
             ("ewg_prepared(gray float32)", "160x120", lambda: M.ewg_prepared(gray160), None,
              rep)]
    for what, size, fn, ref, n in calls:
        fast = t_ms(fn, n) if have_numba else None
        with opencv_path():
            slow = t_ms(fn, n)
        rows.append((what, size, fast, slow, ref))

    snr_rows = [("estimate_snr_db (gcac now)", t_ms(lambda: N.estimate_snr_db(frame640),
                                                    max(20, rep // 4))),
                ("estimate_snr_db (plain: np.quantile, checks twice)",
                 t_ms(lambda: plain_estimate_snr_db(frame640), max(20, rep // 4))),
                ("estimate_noise (gcac now)", t_ms(lambda: N.estimate_noise(frame640),
                                                   max(20, rep // 4)))]
    snr_diff = abs(N.estimate_snr_db(frame640) - plain_estimate_snr_db(frame640)) / abs(
        plain_estimate_snr_db(frame640))

    pieces = [("gradient_energy (2 cv2.Sobel)", lambda g: gradient_energy(g))]
    if have_numba:
        pieces.append(("local_entropy, gcac numba (fixed-point sliding histogram, 8-row bands, equal pairs skipped)",
                       lambda g: local_entropy(g)))
    pieces += [("local_entropy, gcac OpenCV (int32-packed 32-bin box filter)",
                lambda g: _local_entropy_cv(g)),
               ("local_entropy, per-bin cv2.boxFilter loop", entropy_per_bin),
               ("local_entropy, skimage.filters.rank.entropy",
                lambda g: skimage.filters.rank.entropy(quantize(g, 32), np.ones((5, 5), bool)))]
    if ent_nb is not None:
        ent_nb(gray160)  # compile
        pieces.append(("local_entropy, two-row numba scratch (float)", ent_nb))
    piece_rows = [(name, t_ms(lambda: fn(gray160)), t_ms(lambda: fn(gray320), rep // 2))
                  for name, fn in pieces]

    # agreement with the reference and between entropy kernels / paths
    agree = []
    for label, g in (("160x120", gray160), ("320x240", gray320)):
        ours, ref = newg_prepared(g, SNR_DB), reference_newg(g, SNR_DB)
        with opencv_path():
            ours_cv = newg_prepared(g, SNR_DB)
        agree.append((label, ours, ours_cv, ref, abs(ours - ref) / abs(ref),
                      abs(ours - ours_cv) / abs(ours_cv)))
    h_ref = _local_entropy_cv(gray160)
    ent_err = {"per-bin loop": float(np.abs(entropy_per_bin(gray160) - h_ref).max())}
    if have_numba:
        ent_err["gcac numba"] = float(np.abs(local_entropy(gray160) - h_ref).max())
    if ent_nb is not None:
        ent_err["two-row numba scratch"] = float(np.abs(ent_nb(gray160) - h_ref).max())
    inner = skimage.filters.rank.entropy(quantize(gray160, 32), np.ones((5, 5), bool)) / \
        math.log2(25)
    ent_err["skimage rank.entropy (interior)"] = float(
        np.abs(inner - h_ref)[2:-2, 2:-2].max())

    peaks = memorial_peaks()
    text = render(args, source, rows, piece_rows, agree, ent_err, peaks, snr_rows, snr_diff,
                  have_numba)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text)
    return 0


def render(args, source, rows, piece_rows, agree, ent_err, peaks, snr_rows, snr_diff,
           have_numba) -> str:
    out = ["# Metrics benchmark", "",
           f"Machine: {machine()}; one thread (cv2.setNumThreads(1), *_NUM_THREADS=1); "
           f"load average at the end {os.getloadavg()[0]:.2f} (shared machine: other jobs "
           "inflate every figure alike).",
           f"Command: `python bench/metrics.py --repeat {args.repeat}` "
           f"(min over 3 rounds of the median of repeats/3; reference measured in the same run).",
           f"Frame: {source}; SNR {SNR_DB} dB given unless stated.", "",
           "## NEWG per call", "",
           "gcac numba = the default with numba installed (`pip install 'gcac[fast]'`); "
           "gcac OpenCV = `GCAC_NO_NUMBA=1` (or numba absent), same process."
           + ("" if have_numba else " **numba was not available in this run.**"), "",
           "| call | input | gcac numba ms | gcac OpenCV ms | reference ms | "
           "reference / numba | reference / OpenCV |",
           "|---|---|---:|---:|---:|---:|---:|"]
    for what, size, fast, slow, ref in rows:
        f = f"{fast:.3f}" if fast is not None else "-"
        rf = f"{ref / fast:.1f}x" if (ref is not None and fast is not None) else "-"
        rs = f"{ref / slow:.1f}x" if ref is not None else "-"
        r = f"{ref:.3f}" if ref is not None else "-"
        out.append(f"| {what} | {size} | {f} | {slow:.3f} | {r} | {rf} | {rs} |")
    out += ["", "Reference: SPEC 1 NEWG written plainly with `skimage.filters.rank.entropy` "
            "(5x5, 32 bins) and `skimage.filters.sobel`, float64, `scipy.stats.norm.pdf`; "
            "the 640x480 reference includes the same area downsampling to 320.", "",
            "Targets: NEWG at 160x120 <= 0.25 ms and >= 20x faster than the "
            "reference.", "",
            "## SNR estimate at 640x480 (uint8)", "",
            "| call | ms |", "|---|---:|"]
    out += [f"| {n} | {v:.3f} |" for n, v in snr_rows]
    out += ["", f"Relative difference gcac vs plain: {snr_diff:.1e}.", "",
            "## Pieces at 160x120 and 320x240 (float32 gray)", "",
            "| piece | 160x120 ms | 320x240 ms |", "|---|---:|---:|"]
    out += [f"| {n} | {a:.3f} | {b:.3f} |" for n, a, b in piece_rows]
    out += ["", "## Agreement", "",
            "| size | gcac NEWG (numba) | gcac NEWG (OpenCV) | reference NEWG | "
            "rel. diff vs reference | numba vs OpenCV |", "|---|---:|---:|---:|---:|---:|"]
    out += [f"| {s} | {a:.8g} | {c:.8g} | {b:.8g} | {d:.2e} | {e:.1e} |"
            for s, a, c, b, d, e in agree]
    out += ["", "Max |H difference| vs gcac's OpenCV local_entropy at 160x120: " + ", ".join(
        f"{k} {v:.1e}" for k, v in ent_err.items()) + " (the reference differs only in "
        "its 2-pixel border: rank.entropy counts in-image pixels, gcac reflects).", ""]
    if peaks is not None:
        listing, crop, table = peaks
        t, b, l, r = crop
        out += ["## Memorial Church stack (real data)", "",
                f"16 exposures 32 s .. 1/1024 s, blue-free crop rows {t}:{b}, cols {l}:{r} "
                f"({r - l}x{b - t}); default parameters, NEWG with the SNR estimated "
                "from each frame.", "",
                "| metric | best index | best exposure s | value at 32 s | best value | "
                "value at 1/1024 s |", "|---|---:|---:|---:|---:|---:|"]
        for name, vals in table.items():
            sign = 1 if M.higher_is_better(name) else -1
            best = int(np.argmax(sign * np.array(vals)))
            out.append(f"| {name} | {best} | {listing[best][1]:g} | {vals[0]:.4g} | "
                       f"{vals[best]:.4g} | {vals[-1]:.4g} |")
        out += ["", "Per exposure (EWG, NEWG):", "", "| file | exposure s | EWG | NEWG |",
                "|---|---:|---:|---:|"]
        for i, (name, sec) in enumerate(listing):
            out.append(f"| {name} | {sec:g} | {table['ewg'][i]:.4g} | {table['newg'][i]:.4g} |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
