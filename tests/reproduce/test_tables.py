"""The results page from hand-made numbers: the tables, the findings' verdicts, the seed spread,
the ablations and the paper columns (reproduce/tables.py)."""

from __future__ import annotations

import pytest

from waypoint_vln.reproduce.manifest import Ablations, AgentEntry, Manifest
from waypoint_vln.reproduce.paper import PaperNumbers
from waypoint_vln.reproduce.runner import Measured, NotMeasured
from waypoint_vln.reproduce.tables import (
    DIRECTION,
    FAILS,
    HOLDS,
    PARTLY,
    UNMEASURED,
    Context,
    Numbers,
    findings,
    render_results,
)

SPLITS = ["val_seen", "val_unseen"]
NO_PAPER = PaperNumbers({"table1": {}, "table3": {}})
CONTEXT = Context("data/x", "tiny", "4", None, "waypoint-vln reproduce", "reproduce.yaml")


def entry(variant, navigator="cn", seed=0):
    navigator = "lowlevel" if variant == "cma" else navigator
    return AgentEntry(variant, f"pkg:agents/{variant}.pt", navigator, seed)


def measured(sr=0.5, spl=0.4, eet=100.0, sct=0.2, tl=10.0, steps=8.0, r=1.6):
    return Measured({"path_length": tl, "distance_to_goal": 3.0, "oracle_success": sr + 0.1, "success": sr, "spl": spl,
                     "ndtw": 0.5, "eet": eet, "minimal_time": 40.0, "sct": sct, "steps_taken": steps, "collisions": 0.0,
                     "num_episodes": 10, "num_skipped": 0, "waypoint_distance": r})


def build(numbers_of: dict, ablations=("padding", "other-path")):
    """A manifest of the entries in `numbers_of` ({entry: outcome on every split}) and its outcomes."""
    manifest = Manifest(data="data/x", splits=SPLITS, agents=list(numbers_of), ablations=Ablations(instructions=list(ablations)))
    outcomes = {(e.key, s, "given"): o for e, o in numbers_of.items() for s in SPLITS}
    return manifest, outcomes


def verdicts(numbers_of: dict) -> dict[str, str]:
    manifest, outcomes = build(numbers_of)
    return {f.claim.split()[0] + " " + f.claim.split()[1]: f.verdict for f in findings(Numbers(manifest, outcomes), "val_unseen")}


def paper_like() -> dict:
    """Numbers with the paper's shape: WPN half the EET and twice the SCT of HPN, HPN a little
    better in SR / SPL, continuous offsets best, DN 1.5 SPL points below CN."""
    return {
        entry("wpn-cc"): measured(sr=0.40, spl=0.350, eet=100, sct=0.30, tl=9),
        entry("wpn-dc"): measured(sr=0.42, spl=0.360, eet=100, sct=0.30, tl=9),
        entry("wpn-dd"): measured(sr=0.38, spl=0.330, eet=110, sct=0.28, tl=9),
        entry("wpn-d-"): measured(sr=0.36, spl=0.320, eet=110, sct=0.26, tl=9),
        entry("hpn-c"): measured(sr=0.45, spl=0.400, eet=210, sct=0.15, tl=8, r=0.25),
        entry("hpn--"): measured(sr=0.43, spl=0.380, eet=210, sct=0.14, tl=8, r=0.25),
        entry("wpn-dc", "dn"): measured(sr=0.41, spl=0.345, eet=150, sct=0.2),
        entry("wpn-cc", "dn"): measured(sr=0.39, spl=0.335, eet=150, sct=0.2),
    }


def test_findings_hold_on_numbers_shaped_like_the_paper_s():
    found = verdicts(paper_like())
    assert set(found.values()) == {HOLDS}, found


def test_findings_fail_or_hold_in_direction_when_the_numbers_say_so():
    numbers = paper_like()
    numbers[entry("hpn-c")] = measured(sr=0.30, spl=0.20, eet=120, sct=0.29, tl=40)   # HPN barely slower, worse
    numbers[entry("hpn--")] = measured(sr=0.30, spl=0.20, eet=120, sct=0.29, tl=40)
    numbers[entry("wpn-dd")] = measured(sr=0.5, spl=0.50, eet=110, sct=0.28)           # discrete offsets win
    numbers[entry("wpn-dc", "dn")] = measured(spl=0.20)                                  # DN costs 16 points
    numbers[entry("wpn-cc", "dn")] = measured(spl=0.10)
    found = verdicts(numbers)
    assert found["WPN trajectories"] == DIRECTION         # ratio ~0.88: faster, not half
    assert found["WPN's SCT"] == FAILS                     # WPN ~0.29 vs HPN 0.29: not above
    assert found["HPN's SR"] == FAILS
    assert found["Continuous offsets"] == PARTLY           # beats fixed, loses to discrete
    assert found["The discrete"] == DIRECTION
    assert found["Waypoint (WPN)"] == FAILS                # WPN 9 m / ~105 s vs HPN 40 m / 120 s


def test_missing_agents_give_not_measured_findings_and_not_trained_rows():
    numbers = {entry("wpn-dc"): measured(), entry("hpn-c"): NotMeasured("not trained", "pkg:agents/hpn-c.pt: no such checkpoint"),
               entry("cma"): NotMeasured("not trained", "pkg:agents/cma.pt: no such checkpoint")}
    found = verdicts(numbers)
    assert found["WPN trajectories"] == found["HPN's SR"] == found["The discrete"] == UNMEASURED
    manifest, outcomes = build(numbers, ablations=())
    page = render_results(manifest, outcomes, NO_PAPER, CONTEXT)
    assert "| HPN -/C | not trained | - |" in page
    assert "- `hpn-c-cn-seed0` (val_seen, val_unseen): not trained: pkg:agents/hpn-c.pt: no such checkpoint" in page
    assert "| CMA (low-level) | not trained |" in page
    assert "Paper columns: not recorded." in page
    assert "Instruction ablations" not in page


def test_page_rows_units_and_paper_columns():
    numbers = {entry("wpn-dc"): measured(sr=0.5, spl=0.4567, eet=123.456, tl=10.0, steps=8.41, r=1.6)}
    manifest, outcomes = build(numbers, ablations=())
    paper = PaperNumbers({"table1": {"wpn-dc": {"val_unseen": {"SR": 36, "SPL": 34}}}, "table3": {}})
    page = render_results(manifest, outcomes, paper, CONTEXT)
    table1 = page.split("## Table 1")[1].split("## Table 2")[0]
    seen, unseen = table1.split("**val_unseen**")
    assert "| agent | TL (m) | NE (m) | OS (%) | SR (%) | SPL (%) | EET (s) | SCT (%) | actions / episode | waypoint distance (m) | episodes | paper SR | paper SPL |" in unseen
    assert "| WPN D/C | 10.00 | 3.00 | 60.0 | 50.0 | 45.7 | 123.46 | 20.0 | 8.41 | 1.60 | 10 | 36 | 34 |" in unseen
    assert "paper SR" not in seen                          # the paper records val_unseen only
    assert "Paper columns: Table 1 of Krantz et al. (2021)" in table1
    assert "| WPN D/C | 10.00 |" in page.split("## Table 3")[1]   # speed column: 10 m / 123.456 s
    assert "| 0.081 | 10 |" in page.split("## Table 3")[1]


def test_seed_spread_and_ablations():
    numbers = {entry("wpn-dc"): measured(sr=0.50, spl=0.40), entry("wpn-dc", seed=1): measured(sr=0.44, spl=0.37)}
    manifest, outcomes = build(numbers)
    outcomes[(entry("wpn-dc").key, "val_unseen", "padding")] = measured(sr=0.10)
    outcomes[(entry("wpn-dc").key, "val_unseen", "other-path")] = measured(sr=0.30)
    page = render_results(manifest, outcomes, NO_PAPER, CONTEXT)
    assert "| WPN D/C + CN | val_unseen | seed 0: SR 50.0%, SPL 40.0%; seed 1: SR 44.0%, SPL 37.0% | 6.0 | 3.0 |" in page
    assert "| val_unseen | padding | 10.0 |" in page and "| 0.20 | yes |" in page
    assert "| val_unseen | other-path | 30.0 |" in page and "| 0.60 | no |" in page


@pytest.mark.parametrize("missing", ["padding", "other-path"])
def test_an_ablation_without_numbers_says_so(missing):
    manifest, outcomes = build({entry("wpn-dc"): measured()})
    for instruction in ("padding", "other-path"):
        if instruction != missing:
            outcomes[(entry("wpn-dc").key, "val_unseen", instruction)] = measured(sr=0.1)
    page = render_results(manifest, outcomes, NO_PAPER, CONTEXT)
    assert f"| val_unseen | {missing} | not measured | - |" in page


def test_the_page_depends_only_on_the_numbers():
    manifest, outcomes = build(paper_like())
    assert render_results(manifest, outcomes, NO_PAPER, CONTEXT) == render_results(manifest, dict(outcomes), NO_PAPER, CONTEXT)


def test_il_against_ppo_fine_tuning():
    il, tuned = AgentEntry("wpn-dc", "pkg:agents/wpn-dc-il.pt", "cn", 0, "il"), entry("wpn-dc")
    numbers = {il: Measured(measured(sr=0.42, spl=0.37, eet=120).values, "il"), tuned: Measured(measured(sr=0.50, spl=0.40, eet=100).values, "ppo")}
    manifest, outcomes = build(numbers, ablations=())
    page = render_results(manifest, outcomes, NO_PAPER, CONTEXT)
    section = page.split("## What PPO fine-tuning adds over IL")[1]
    assert "| WPN D/C + CN, seed 0 | val_unseen | IL -> PPO | 42.0 -> 50.0 (+8.0) | 37.0 -> 40.0 (+3.0) |" in section
    assert "| 120.00 -> 100.00 (-20.00) |" in section
    assert "## Seed spread" in page and "seed 0: SR 42.0%" not in page      # the IL entry is no second seed
    assert "| WPN D/C | 10.00 | 3.00 | 60.0 | 50.0 |" in page                  # Table 1 shows the agent as shipped
    numbers[tuned] = Measured(numbers[tuned].values, "il")
    manifest, outcomes = build(numbers, ablations=())
    assert "| val_unseen | no numbers for the PPO agent |" in render_results(manifest, outcomes, NO_PAPER, CONTEXT)


def test_ppo_agent_beside_a_shipped_il_agent():
    """When IL stays the shipped agent, an entry naming `ppo` gives the comparison the other way round."""
    shipped, tuned = entry("wpn-dc"), AgentEntry("wpn-dc", "pkg:agents/wpn-dc-ppo.pt", "cn", 0, "ppo")
    numbers = {shipped: Measured(measured(sr=0.30, spl=0.25).values, "il"), tuned: Measured(measured(sr=0.20, spl=0.18).values, "ppo")}
    manifest, outcomes = build(numbers, ablations=())
    page = render_results(manifest, outcomes, NO_PAPER, CONTEXT)
    section = page.split("## What PPO fine-tuning adds over IL")[1]
    assert "| WPN D/C + CN, seed 0 | val_unseen | IL -> PPO | 30.0 -> 20.0 (-10.0) | 25.0 -> 18.0 (-7.0) |" in section
    assert "| WPN D/C | 10.00 | 3.00 | 40.0 | 30.0 | 25.0 |" in page         # Table 1 keeps the shipped IL agent


def test_an_agent_of_another_recipe_is_no_table_row_but_has_its_section_seeds_and_ablations():
    tables_agent = entry("wpn-dc")
    wide = [AgentEntry("wpn-dc", f"pkg:agents/wpn-dc-wide{s}.pt", "cn", seed, recipe="il-wpn-dc-wide")
            for seed, s in ((0, ""), (1, "-seed1"))]
    numbers = {tables_agent: measured(sr=0.27, spl=0.20), wide[0]: measured(sr=0.33, spl=0.26), wide[1]: measured(sr=0.27, spl=0.24)}
    manifest, outcomes = build(numbers)
    manifest = Manifest(data="data/x", splits=SPLITS, agents=manifest.agents,
                        ablations=Ablations(recipe="il-wpn-dc-wide", instructions=["padding"]))
    outcomes[(wide[0].key, "val_unseen", "padding")] = measured(sr=0.11)
    assert wide[0].key == "wpn-dc-il-wpn-dc-wide-cn-seed0" and tables_agent.key == "wpn-dc-cn-seed0"
    page = render_results(manifest, outcomes, NO_PAPER, CONTEXT)
    table1 = page.split("## Table 1")[1].split("## Table 2")[0]
    assert "| WPN D/C | 10.00 | 3.00 | 37.0 | 27.0 | 20.0 |" in table1 and "33.0" not in table1
    recipes = page.split("## Training recipes")[1].split("## Seed spread")[0]
    assert "| WPN D/C + CN, as in the tables, seed 0 | 10.00 | 3.00 | 37.0 | 27.0 | 20.0 |" in recipes
    assert "| WPN D/C + CN, il-wpn-dc-wide, seed 0 | 10.00 | 3.00 | 43.0 | 33.0 | 26.0 |" in recipes
    assert "| WPN D/C + CN, il-wpn-dc-wide, seed 1 | 10.00 | 3.00 | 37.0 | 27.0 | 24.0 |" in recipes
    assert ("| WPN D/C (il-wpn-dc-wide) + CN | val_unseen | seed 0: SR 33.0%, SPL 26.0%; seed 1: SR 27.0%, SPL 24.0% "
            "| 6.0 | 2.0 |") in page
    ablations = page.split("## Instruction ablations of WPN D/C (il-wpn-dc-wide) + CN")[1]
    assert "| val_unseen | given | 33.0 |" in ablations and "| val_unseen | padding | 11.0 |" in ablations
    assert "| 0.33 | yes |" in ablations


def test_a_page_without_recipes_has_no_recipes_section():
    manifest, outcomes = build(paper_like())
    assert "## Training recipes" not in render_results(manifest, outcomes, NO_PAPER, CONTEXT)
