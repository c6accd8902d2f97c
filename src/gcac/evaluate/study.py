"""Parameter studies: controller options x scenes x seeds, scored like ``gcac bench``.

A grid (a JSON file, :func:`load_grid`) names one controller, the options to vary with
their values (every combination is run), the scenes, seeds, frames and image sizes::

    {"controller": "GT",
     "options": {"hysteresis": [0.05, 0.1, 0.2], "white_guard": [0.4, 0.9]},
     "fixed": {},
     "scenes": ["corridor", "office"],
     "seeds": 5,
     "frames": 200,
     "sizes": [[320, 240]],
     "baselines": ["AE"]}

``seeds`` is a count (seeds 0..N-1) or a list; ``fixed`` options apply to every run;
``baselines`` are other controllers run at their defaults for reference; the controller's
own defaults are run too (``"defaults": false`` to skip) and every option set is compared
with them, paired by seed (:mod:`gcac.evaluate.seeds`). Each (scene, size, option set, seed)
is one task of :func:`gcac.evaluate.bench.bench` (in-process or on Ray).

The **effect of an option** at one value is, per seed, the mean of a metric over the runs
holding that value (the other options' combinations averaged: a main effect of a full
factorial design), then the mean and Student-t 95 % interval of that over seeds.
To choose a default on some seeds and report it on others, run the grid twice with
disjoint ``seeds`` (``gcac study GRID --seeds 5 6 7 8 9``).
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .bench import BenchResult, bench, variant_label
from .seeds import METRICS, interval, seed_tables

__all__ = ["StudyGrid", "StudyResult", "load_grid", "study", "effects", "to_markdown",
           "plot_effects"]

_KEYS = {"controller", "options", "fixed", "scenes", "seeds", "frames", "sizes", "baselines",
         "defaults"}


@dataclass(frozen=True)
class StudyGrid:
    """A parameter study (module docstring).

    Attributes
    ----------
    controller : str
    options : dict of str -> list
        Options varied, with their values (full factorial).
    fixed : dict
        Options applied to every run of ``controller``.
    scenes : tuple of str
    seeds : tuple of int
    frames : int
    sizes : tuple of (int, int)
        Simulated image sizes ``(width, height)``, pixels.
    baselines : tuple of str
        Other controllers run at their defaults.
    defaults : bool
        Also run ``controller`` at its defaults (with ``fixed``), the reference of the
        paired comparisons.
    """

    controller: str
    options: dict
    fixed: dict = field(default_factory=dict)
    scenes: tuple = ("corridor", "office")
    seeds: tuple = (0, 1, 2, 3, 4)
    frames: int = 200
    sizes: tuple = ((320, 240),)
    baselines: tuple = ()
    defaults: bool = True

    def option_sets(self) -> list[dict]:
        """Every combination of the varied options (each with ``fixed``), in grid order."""
        names = list(self.options)
        return [{**self.fixed, **dict(zip(names, values))}
                for values in itertools.product(*(self.options[n] for n in names))]

    def variants(self) -> list[tuple]:
        """``(controller, options)`` of every run group: defaults, the grid, the baselines."""
        out = [(self.controller, dict(self.fixed))] if self.defaults else []
        out += [(self.controller, o) for o in self.option_sets()]
        out += [(b, {}) for b in self.baselines]
        unique = {}
        for c, o in out:
            unique.setdefault((c, variant_label(o)), (c, o))
        return list(unique.values())

    def to_dict(self) -> dict:
        return {"controller": self.controller, "options": self.options, "fixed": self.fixed,
                "scenes": list(self.scenes), "seeds": list(self.seeds), "frames": self.frames,
                "sizes": [list(s) for s in self.sizes], "baselines": list(self.baselines),
                "defaults": self.defaults}


def _seeds(value) -> tuple:
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise ValueError(f"grid 'seeds' as a count must be >= 1, got {value}")
        return tuple(range(value))
    if (isinstance(value, list) and value
            and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)):
        return tuple(dict.fromkeys(value))
    raise ValueError(f"grid 'seeds' must be a count N >= 1 or a list of integers >= 0, "
                     f"got {value!r}")


def _sizes(value) -> tuple:
    try:
        sizes = tuple((int(w), int(h)) for w, h in value)
    except (TypeError, ValueError):
        sizes = ()
    if not sizes or min(min(s) for s in sizes) < 16:
        raise ValueError(f"grid 'sizes' must be a list of [width, height] pairs of at least "
                         f"16 pixels, got {value!r}")
    return sizes


def _check_options(controller: str, fixed: dict, sets: list) -> None:
    """Build the controller once per option set: a bad option fails here, not in a task."""
    from .. import control
    for opts in [fixed] + sets:
        try:
            control.get(controller, **opts)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"grid option set {variant_label(opts) or 'defaults'} for "
                             f"{controller}: {exc}") from None


def load_grid(source, *, seeds=None) -> StudyGrid:
    """A :class:`StudyGrid` from a JSON file (path) or a dict, checked.

    Parameters
    ----------
    source : str, Path or dict
    seeds : sequence of int, optional
        Override the grid's seeds (e.g. the held-out seeds of a report run).

    Raises
    ------
    ValueError
        Unknown keys, bad values, or an option the controller rejects.
    """
    if isinstance(source, dict):
        data = dict(source)
    else:
        path = Path(source)
        if not path.exists():
            raise FileNotFoundError(f"grid file {path} not found")
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"grid file {path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError("a grid is a JSON object with keys " + ", ".join(sorted(_KEYS)))
    unknown = set(data) - _KEYS
    if unknown:
        raise ValueError(f"unknown grid keys {sorted(unknown)}; accepted: {sorted(_KEYS)}")
    if "controller" not in data or "options" not in data:
        raise ValueError("a grid needs 'controller' and 'options' (option -> list of values)")
    options = data["options"]
    if (not isinstance(options, dict) or not options
            or not all(isinstance(v, list) and v for v in options.values())):
        raise ValueError(f"grid 'options' must map each option name to a non-empty list of "
                         f"values, got {options!r}")
    frames = data.get("frames", 200)
    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 2:
        raise ValueError(f"grid 'frames' must be an integer >= 2, got {frames!r}")
    scenes = data.get("scenes", ["corridor", "office"])
    if not isinstance(scenes, list) or not scenes or not all(isinstance(s, str) for s in scenes):
        raise ValueError(f"grid 'scenes' must be a non-empty list of scene names, got {scenes!r}")
    fixed = data.get("fixed", {})
    if not isinstance(fixed, dict):
        raise ValueError(f"grid 'fixed' must map option names to values, got {fixed!r}")
    baselines = data.get("baselines", [])
    if not isinstance(baselines, list) or not all(isinstance(b, str) for b in baselines):
        raise ValueError(f"grid 'baselines' must be a list of controller names, got {baselines!r}")
    defaults = data.get("defaults", True)
    if not isinstance(defaults, bool):
        raise ValueError(f"grid 'defaults' must be true or false, got {defaults!r}")
    from ..control import controller_class
    # runs are recorded under the controller's own name ("GT"), whatever case the grid used
    name = controller_class(str(data["controller"])).name
    baselines = [controller_class(b).name for b in baselines]
    grid = StudyGrid(
        controller=name, options=options, fixed=dict(fixed),
        scenes=tuple(scenes), frames=frames,
        seeds=_seeds(list(seeds) if seeds is not None else data.get("seeds", 5)),
        sizes=_sizes(data.get("sizes", [[320, 240]])),
        baselines=tuple(baselines), defaults=defaults)
    _check_options(grid.controller, grid.fixed, grid.option_sets())
    for b in grid.baselines:
        _check_options(b, {}, [])
    return grid


@dataclass
class StudyResult:
    """A study's grid and its benchmark runs (one per scene, size, option set and seed)."""

    grid: StudyGrid
    bench: BenchResult

    def rows(self) -> list[dict]:
        return [r.summary() for r in self.bench.runs]

    def to_dict(self) -> dict:
        from .seeds import compare_to, summarise_seeds
        rows = self.rows()
        return {"grid": self.grid.to_dict(), "seconds": self.bench.seconds,
                "failed": self.bench.failed, "over_seeds": summarise_seeds(rows),
                "paired_vs_defaults": compare_to(rows, (self.grid.controller,
                                                        variant_label(self.grid.fixed))),
                "effects": effects(self), "runs": rows}


def study(grid: StudyGrid, *, workers: int | None = 1, address: str | None = None,
          progress: bool | None = None) -> StudyResult:
    """Run every (scene, size, option set, seed) of ``grid`` (see :func:`bench`)."""
    result = bench(scenes=grid.scenes, variants=grid.variants(), seeds=grid.seeds,
                   sizes=grid.sizes, frames=grid.frames, optimizer=False, progress=progress,
                   workers=workers, address=address)
    return StudyResult(grid, result)


def _same(a, b) -> bool:
    return json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True,
                                                                    default=str)


def effects(result: StudyResult) -> list[dict]:
    """Main effect of each option value per scene and size (module docstring).

    Returns
    -------
    list of dict
        ``option``, ``value``, ``scene``, ``size`` and per metric ``{"mean", "half_width",
        "n"}`` (Student-t 95 % over seeds of the per-seed mean over the other options).
    """
    grid = result.grid
    runs = [r for r in result.bench.runs if r.controller == grid.controller
            and any(_same(r.options, o) for o in grid.option_sets())]
    out = []
    for name, values in grid.options.items():
        for value in values:
            held = [r for r in runs if _same(r.options.get(name), value)]
            for scene, size in dict.fromkeys((r.scene, (r.width, r.height)) for r in held):
                cell = [r for r in held if (r.scene, (r.width, r.height)) == (scene, size)]
                item = {"option": name, "value": value, "scene": scene,
                        "size": f"{size[0]}x{size[1]}"}
                for m in METRICS:
                    per_seed = {}
                    for r in cell:
                        per_seed.setdefault(r.seed, []).append(r.summary()[m])
                    mean, half, n = interval([np.mean(v) for v in per_seed.values()])
                    item[m] = {"mean": mean, "half_width": half, "n": n}
                out.append(item)
    return out


def to_markdown(result: StudyResult, *, command: str = "gcac study") -> str:
    """Tables: every option set over seeds, paired against the defaults, and main effects."""
    from .bench import _machine
    g = result.grid
    ref = (g.controller, variant_label(g.fixed))
    lines = [f"Machine: {_machine()}. Whole run {result.bench.seconds:.0f} s.",
             f"Command: `{command}` ({g.controller}; options varied: "
             + ", ".join(f"{k} in {v}" for k, v in g.options.items())
             + (f"; fixed: {variant_label(g.fixed)}" if g.fixed else "")
             + f"; scenes {', '.join(g.scenes)}; {g.frames} frames at "
             + ", ".join(f"{w}x{h}" for w, h in g.sizes)
             + f"; noise seeds {', '.join(map(str, g.seeds))}).", "",
             "### Every option set", ""]
    rows = result.rows()
    lines += seed_tables(rows, reference=ref)
    lines += ["", "### Main effect of each option", "",
              "Per seed, the mean over the runs holding the value (the other options' values "
              "averaged), then mean ± Student-t 95 % half-width over seeds.", "",
              "| option | value | scene | size | " + " | ".join(METRICS[m][0] for m in METRICS)
              + " |", "|---|---|---|---|" + "---:|" * len(METRICS)]
    for e in effects(result):
        cells = []
        for m in METRICS:
            _, scale, nd = METRICS[m]
            mean, half = e[m]["mean"] * scale, e[m]["half_width"] * scale
            cells.append(f"{mean:.{nd}f}" + (f" ± {half:.{nd}f}" if np.isfinite(half) else ""))
        lines.append(f"| {e['option']} | {e['value']} | {e['scene']} | {e['size']} | "
                     + " | ".join(cells) + " |")
    if result.bench.failed:
        lines += ["", "### Failed tasks", ""]
        lines += [f"- {' '.join(f'{k}={v}' for k, v in f.items() if k != 'error')}: "
                  f"{f['error'].splitlines()[0]}" for f in result.bench.failed]
    return "\n".join(lines) + "\n"


def plot_effects(result: StudyResult, path) -> Path:
    """One panel per (metric, option): the metric against the option's values, a line per
    scene and size, error bars the Student-t 95 % interval over seeds."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eff = effects(result)
    opts = list(result.grid.options)
    fig, axes = plt.subplots(len(METRICS), len(opts), figsize=(3.6 * len(opts) + 1, 11),
                             squeeze=False, sharex="col")
    for j, name in enumerate(opts):
        values = result.grid.options[name]
        x = np.arange(len(values))
        groups = dict.fromkeys((e["scene"], e["size"]) for e in eff if e["option"] == name)
        for i, m in enumerate(METRICS):
            label, scale, _ = METRICS[m]
            ax = axes[i][j]
            for scene, size in groups:
                pts = {json.dumps(e["value"], default=str): e[m] for e in eff
                       if e["option"] == name and (e["scene"], e["size"]) == (scene, size)}
                ys = [pts.get(json.dumps(v, default=str), {"mean": np.nan}) for v in values]
                ax.errorbar(x, [y["mean"] * scale for y in ys],
                            yerr=np.nan_to_num([y.get("half_width", np.nan) * scale for y in ys]),
                            marker="o", capsize=3, lw=1, label=f"{scene} {size}")
            ax.set_xticks(x, [str(v) for v in values])
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
            if i == len(METRICS) - 1:
                ax.set_xlabel(name)
        axes[0][j].set_title(f"effect of {name}", fontsize=9)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{result.grid.controller}: mean over {len(result.grid.seeds)} seeds "
                 "(95 % t-interval)", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
