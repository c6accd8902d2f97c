"""Assemble BENCHMARKS.md from the per-topic results in bench/results/*.md.

Each bench script writes its own bench/results/<topic>.md (tables, the machine it ran on,
the command that reproduces it); this script only concatenates them, in a fixed order,
under a short index, so BENCHMARKS.md never holds a number no script produced.

    python bench/collect.py
"""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
ORDER = ("summary", "metrics", "synthesis", "optimizer", "optimizer_design", "camera", "control",
         "profile_after_session6", "profile_before_session6", "profile_light", "profile_after", "profile_after_2threads",
         "profile_before", "profile_nonumba_after",
         "profile_nonumba_before", "fast_decision_check",
         "seed_size", "seed_size_light", "held_frames_session6", "held_frames", "install",
         "controllers", "stable_gt", "oracle", "unknown_pixels", "held_frame_metric", "tracker_tolerance", "seeds", "real_scenes", "gt_diagnosis",
         "clip_cap", "guards", "restructure", "restructure_session5", "restructure_session6",
         "parallel", "parallel_3repeats", "parallel_load2", "parallel_busy", "lux_table",
         "fidelity", "tracking", "soak",
         "soak_rates")


def main() -> None:
    files = {p.stem: p for p in RESULTS.glob("*.md")}
    names = [n for n in ORDER if n in files] + sorted(set(files) - set(ORDER))
    parts = ["# gcac benchmarks\n",
             "Every section below is written by a script in `bench/` (named in the section, with "
             "the command that reproduces it and the machine it ran on) and collected here by "
             "`python bench/collect.py`. Timings are medians of repeated runs; ratios compare "
             "against a reference measured in the same run.\n",
             "Sections: " + ", ".join(f"[{n}](#{n})" for n in names) + "\n"]
    for name in names:
        text = files[name].read_text().strip()
        parts.append(f'<a id="{name}"></a>\n\n{text}\n')
    (ROOT / "BENCHMARKS.md").write_text("\n".join(parts))
    print(f"wrote BENCHMARKS.md from {len(names)} sections: {', '.join(names)}")


if __name__ == "__main__":
    main()
