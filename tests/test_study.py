"""gcac.evaluate.study and ``gcac study``: grids, main effects, paired against the defaults."""
from __future__ import annotations

import json

import numpy as np
import pytest

from gcac.cli import main
from gcac.evaluate.study import effects, load_grid, plot_effects, study, to_markdown

GRID = {"controller": "AE", "options": {"target": [0.3, 0.6], "k": [0.2, 0.5]},
        "scenes": ["office"], "seeds": 2, "frames": 6, "sizes": [[64, 48]],
        "baselines": ["fixed"]}


@pytest.fixture(scope="module")
def result():
    return study(load_grid(GRID), progress=False)


def test_grid_expands_to_every_combination_plus_defaults_and_baselines():
    g = load_grid(GRID)
    assert g.seeds == (0, 1) and g.sizes == ((64, 48),)
    assert g.option_sets() == [{"target": 0.3, "k": 0.2}, {"target": 0.3, "k": 0.5},
                               {"target": 0.6, "k": 0.2}, {"target": 0.6, "k": 0.5}]
    assert [(c, o) for c, o in g.variants()][0] == ("AE", {})
    assert g.variants()[-1] == ("fixed", {}) and len(g.variants()) == 6
    assert load_grid(GRID, seeds=[7, 9]).seeds == (7, 9)
    # the controller named again as a baseline is its defaults group, not a second one
    again = load_grid({**GRID, "baselines": ["AE", "fixed"]})
    assert [c for c, _ in again.variants()] == ["AE"] * 5 + ["fixed"]


@pytest.mark.parametrize("bad, match", [
    ({"options": {"target": [0.3]}}, "needs 'controller'"),
    ({**GRID, "colour": 1}, "unknown grid keys"),
    ({**GRID, "options": {"target": []}}, "non-empty list"),
    ({**GRID, "options": {"target": [1.5]}}, r"target=1.5 for AE: target must be a finite number > 0 and < 1"),
    ({**GRID, "options": {"no_such_option": [1]}}, "no_such_option=1 for AE"),
    ({**GRID, "seeds": 0}, "'seeds' as a count must be >= 1"),
    ({**GRID, "sizes": [[8, 8]]}, "at least 16 pixels"),
    ({**GRID, "frames": 1}, "'frames' must be an integer >= 2"),
    ({**GRID, "baselines": ["nope"]}, "unknown controller"),
    ({**GRID, "fixed": [1]}, "'fixed' must map option names"),
    ({**GRID, "baselines": 5}, "'baselines' must be a list"),
    ({**GRID, "defaults": "false"}, "'defaults' must be true or false"),
])
def test_bad_grids_are_rejected_before_running(bad, match):
    with pytest.raises(ValueError, match=match):
        load_grid(bad)


def test_controller_names_any_case_are_the_runs_names():
    """Runs are recorded as "AE" / "fixed": a grid saying "ae" must still find them."""
    g = load_grid({**GRID, "controller": "ae", "baselines": ["FIXED"]})
    assert g.controller == "AE" and g.baselines == ("fixed",)


def test_every_run_and_the_main_effect(result):
    runs = result.bench.runs
    assert len(runs) == 6 * 2 and not result.bench.failed
    eff = {(e["option"], e["value"]): e for e in effects(result)}
    assert set(eff) == {("target", 0.3), ("target", 0.6), ("k", 0.2), ("k", 0.5)}
    # the main effect of target=0.6 is, per seed, the mean over k of the two runs holding it
    per_seed = [np.mean([r.summary()["mean_saturated"] for r in runs
                         if r.seed == s and r.options.get("target") == 0.6]) for s in (0, 1)]
    assert eff[("target", 0.6)]["mean_saturated"]["mean"] == pytest.approx(np.mean(per_seed))
    assert eff[("target", 0.6)]["mean_saturated"]["n"] == 2
    # a brighter AE target saturates more of the office window
    assert (eff[("target", 0.6)]["mean_saturated"]["mean"]
            > eff[("target", 0.3)]["mean_saturated"]["mean"])


def test_report_and_plot(result, tmp_path):
    md = to_markdown(result, command="gcac study grid.json")
    assert "Paired differences against AE" in md and "| target | 0.3 | office | 64x48 |" in md
    assert "AE (k=0.2 target=0.3)" in md and "| office | 64x48 | fixed | 2 |" in md
    assert plot_effects(result, tmp_path / "e.png").stat().st_size > 1000
    d = result.to_dict()
    assert len(d["paired_vs_defaults"]) == 5 and len(d["effects"]) == 4
    json.dumps(d, default=float)


def test_cli_study(tmp_path, capsys):
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps({**GRID, "options": {"target": [0.4]}, "baselines": []}))
    rc = main(["study", str(grid), "--seeds", "3", "5", "--out", str(tmp_path / "o"),
               "--json", "--no-plots"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["grid"]["seeds"] == [3, 5] and len(d["runs"]) == 4
    assert (tmp_path / "o" / "study.md").exists()
    grid.write_text("{not json")
    assert main(["study", str(grid), "--out", str(tmp_path / "o")]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    assert main(["study", str(tmp_path / "missing.json")]) == 2
