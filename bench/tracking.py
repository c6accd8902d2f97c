"""Cost of gcac.evaluate.tracking: evaluate_stream per frame pair at 320x240 and 640x480.

Times a 21-frame smooth pan over a textured procedural scene (20 pairs) with ground-truth
homographies, on one thread, and splits the cost into ORB detection, matching + RANSAC and
KLT. Writes ``bench/results/tracking.md``.

    python bench/tracking.py [--repeat 7]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, median_time_s, one_thread  # noqa: E402

one_thread()

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from gcac.evaluate import tracking as trk  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "tracking.md"
N_FRAMES = 21


def scene(w: int, h: int, seed: int = 0) -> np.ndarray:
    """Smooth random blobs at two scales (cell sizes relative to a 320-px view), float."""
    rng = np.random.default_rng(seed)
    img = np.zeros((h, w), np.float32)
    scale = w / 520.0
    for cell, amp in ((8, 0.5), (24, 0.35)):
        c = max(2, int(round(cell * scale)))
        coarse = rng.random((h // c + 2, w // c + 2)).astype(np.float32)
        img += amp * cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)[:h, :w]
    return (img - img.min()) / (img.max() - img.min())


def stream(width: int, height: int):
    """A pan of N_FRAMES uint8 frames and its N_FRAMES - 1 true homographies."""
    s = width / 320.0
    sc = scene(int(520 * s), int(400 * s))
    rng = np.random.default_rng(1)
    frames, hs, prev = [], [], None
    for i in range(N_FRAMES):
        h = np.array([[1.0, 0, -60 * s - 1.5 * s * i], [0, 1.0, -60 * s - 0.5 * s * i], [0, 0, 1]])
        v = cv2.warpPerspective(sc, h, (width, height), flags=cv2.INTER_LINEAR)
        v = np.clip(0.1 + 0.8 * v + rng.normal(0, 0.01, v.shape), 0, 1)
        frames.append(np.rint(v * 255).astype(np.uint8))
        if prev is not None:
            hs.append(h @ np.linalg.inv(prev))
        prev = h
    return frames, hs


def stages(frames, hs, repeat: int) -> dict:
    """Per-pair median seconds of each stage."""
    orb = trk.make_orb()
    feats = [trk._detect(f, orb) for f in frames]
    shape = frames[0].shape
    pairs = N_FRAMES - 1

    def detect():
        for f in frames[1:]:
            trk._detect(f, orb)

    def match():
        for i in range(pairs):
            trk._match_features(feats[i], feats[i + 1], shape, hs[i], ratio=trk.RATIO,
                                ransac_px=trk.RANSAC_PX)

    def klt():
        t = trk.KLTTracker()
        for f in frames:
            t.update(f)

    def total():
        trk.evaluate_stream(frames, true_h=hs)

    return {name: median_time_s(fn, repeat=repeat, warmup=1) / pairs
            for name, fn in (("total", total), ("orb_detect", detect), ("match_ransac", match),
                             ("klt", klt))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    rows = []
    for w, h in ((320, 240), (640, 480)):
        frames, hs = stream(w, h)
        st = trk.evaluate_stream(frames, true_h=hs)
        t = stages(frames, hs, args.repeat)
        rows.append((w, h, t, st))
        print(f"{w}x{h}: {t['total'] * 1e3:.1f} ms/pair", flush=True)
    lines = [
        "# Tracking evaluation cost (`gcac.evaluate.tracking`)",
        "",
        f"Machine: {machine()}; OpenCV {cv2.__version__}, one thread.",
        f"Stream: a {N_FRAMES}-frame smooth pan over a textured procedural scene (20 pairs), "
        "uint8, with true homographies; ORB 1000 features (FAST 20 per cell, 7 where a cell "
        "finds none, as ORB-SLAM), ratio 0.8, "
        "RANSAC 3 px, KLT 300 corners (re-detect below 100). Median of "
        f"{args.repeat} runs, per frame pair.",
        "",
        "| size | total ms/pair | ORB detect ms | match + RANSAC ms | KLT ms | "
        "1,000 frames s | inliers (median) | KLT track length (frames) | failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for w, h, t, st in rows:
        lines.append(
            f"| {w}x{h} | {t['total'] * 1e3:.1f} | {t['orb_detect'] * 1e3:.1f} | "
            f"{t['match_ransac'] * 1e3:.1f} | {t['klt'] * 1e3:.1f} | {t['total'] * 999:.1f} | "
            f"{st.median_inliers:.0f} | {st.mean_track_length:.1f} | {st.failures} |")
    lines += ["", "Stage times are measured separately, so they need not add up exactly to "
              "the total. Timings on a shared 2-core machine are noisy.", "",
              "Reproduce: `python bench/tracking.py`", ""]
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text("\n".join(lines))
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
