"""Every controller on every scene over several noise seeds (issue 14's multi-seed table).

Runs ``gcac.evaluate.bench.bench`` with ``--seeds`` on Ray (or in-process with
``--workers 1``) and writes bench/results/seeds.md (mean +- Student-t 95 % interval over
seeds per scene and controller; paired differences against AE), seeds.json and
seeds_failures.png.

    nice -n 5 python bench/seeds.py                      # 5 seeds, 450 frames, 320x240, 2 workers
    nice -n 5 python bench/seeds.py --size 640 480 --out-name seeds_640
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT  # noqa: E402

from gcac.evaluate.bench import CONTROLLERS, SCENES, bench, to_markdown, write_report  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (default 5)")
    ap.add_argument("--frames", type=int, default=450)
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    ap.add_argument("--scenes", nargs="+", default=list(SCENES))
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out-name", default="seeds", help="bench/results/<name>.md (default seeds)")
    a = ap.parse_args(argv)
    load0 = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    result = bench(scenes=a.scenes, controllers=a.controllers, frames=a.frames,
                   sizes=[tuple(a.size)], seeds=list(range(a.seeds)), optimizer=False,
                   workers=a.workers, progress=True)
    load1 = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    command = (f"gcac bench --size {a.size[0]} {a.size[1]} --frames {a.frames} --seeds {a.seeds}"
               f" --scenes {' '.join(a.scenes)} --controllers {' '.join(a.controllers)}")
    md = to_markdown(result, command=command)
    res = ROOT / "bench" / "results"
    with tempfile.TemporaryDirectory() as tmp:
        write_report(result, tmp, command=command)
        shutil.copy(Path(tmp) / "controllers_failures.png", res / f"{a.out_name}_failures.png")
    head = [f"# Controllers over {a.seeds} noise seeds ({a.size[0]}x{a.size[1]}, "
            f"{a.frames} frames)", "",
            f"Reproduce: `nice -n 5 python bench/seeds.py {' '.join(argv or sys.argv[1:])}` "
            f"(the same numbers as "
            f"`{command}`, which runs in-process). Load (`uptime`) at start: `{load0}`; at end: "
            f"`{load1}` (shared machine: the wall time and the decision times below depend on "
            f"it, the tracking numbers do not; the speed benchmark is bench/control.py).", "",
            f"![failures](bench/results/{a.out_name}_failures.png)", "", ""]
    (res / f"{a.out_name}.md").write_text("\n".join(head) + md)
    (res / f"{a.out_name}.json").write_text(json.dumps(result.to_dict(), indent=1, default=float))
    print("\n".join(head) + md)
    return 1 if result.failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
