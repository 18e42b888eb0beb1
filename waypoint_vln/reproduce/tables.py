"""docs/results.md from the numbers (pure: no evaluation, no file access).

`render_results(manifest, outcomes, paper, context)` writes the page: Table 1 (the six action
spaces, continuous navigator), Table 2 (WPN D/C and C/C with both navigators), Table 3 (the
waypoint agents beside the low-level baseline), the paper's findings each checked against our
numbers (`findings`), the agents of other training recipes (`recipes_section`), the seed
spread, the IL / PPO comparison, the instruction ablations and what limits the manifest's `fit`
agent (`fit_section`: a training-split sample beside its validation rows, the failure breakdown
of each, a verdict). Every table row is one manifest entry (`Numbers.entry`: the first one
listed for its variant and navigator without a recipe); an entry without numbers shows its
status ("not trained", "not evaluated", "evaluation failed"); the page ends with the reason of
each.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from waypoint_vln.builtin.benchmark import STOREY_APART
from waypoint_vln.eval.evaluator import EvalConfig, format_metric
from waypoint_vln.models.variants import VARIANTS
from waypoint_vln.reproduce.manifest import LOW_LEVEL_VARIANTS, AgentEntry, Manifest
from waypoint_vln.reproduce.paper import PAPER_FILE_NAME, PaperNumbers
from waypoint_vln.reproduce.runner import GIVEN, Measured, NotMeasured, Outcome
from waypoint_vln.train.decisions import DECISION_INSTRUCTIONS

LABELS = {"wpn-cc": "WPN C/C", "wpn-dc": "WPN D/C", "wpn-dd": "WPN D/D", "wpn-d-": "WPN D/-",
          "hpn-c": "HPN -/C", "hpn--": "HPN -/-", "cma": "CMA (low-level)", "seq2seq": "Seq2Seq (low-level)"}
"""Variant name -> the paper's notation (network, distance head / offset head)."""
NAVIGATOR_LABELS = {"cn": "CN", "dn": "DN", "lowlevel": "low-level actions"}
WPN = tuple(v for v in VARIANTS if v.startswith("wpn"))
HPN = tuple(v for v in VARIANTS if v.startswith("hpn"))
COLUMNS = (
    ("path_length", "TL (m)", "m", "TL"),
    ("distance_to_goal", "NE (m)", "m", "NE"),
    ("oracle_success", "OS (%)", "fraction", "OS"),
    ("success", "SR (%)", "fraction", "SR"),
    ("spl", "SPL (%)", "fraction", "SPL"),
    ("eet", "EET (s)", "s", "EET"),
    ("sct", "SCT (%)", "fraction", "SCT"),
    ("steps_taken", "actions / episode", "actions", None),
    ("waypoint_distance", "waypoint distance (m)", "m", None),
)
"""(value key, column title, unit, the paper's metric name or None) of the metric tables."""
SPEED = ("speed", "speed TL/EET (m/s)", "m/s", None)
EET_RATIO_BAND = (0.35, 0.65)
"""WPN EET / HPN EET counts as "about half" inside this band."""
SCT_RATIO_BAND = (1.5, 2.5)
"""WPN SCT / HPN SCT counts as "about twice" inside this band."""
DN_COST_BAND = (0.5, 3.0)
"""SPL(CN) - SPL(DN), in percentage points, counts as "1-2 points" inside this band."""
ABLATION_TARGET = 1 / 3
"""An instruction ablation should keep at most this share of the agent's SR."""
FIT_GAP_POINTS = 5.0
"""SR on the training sample at most this many percentage points above the validation SR: the
agent fits its training episodes no better than unseen ones (it underfits); more: it overfits."""
HOLDS, DIRECTION, PARTLY, FAILS, UNMEASURED = ("holds", "holds in direction only", "partly holds",
                                               "does not hold", "not measured")


@dataclass(frozen=True)
class Context:
    """What the page says about the run: the data and how much of each split was evaluated."""

    data: str
    """The benchmark directory as given."""
    profile: str | None
    """Its profile (benchmark.json), e.g. standard."""
    benchmark_version: str | None
    max_episodes: int | None
    """The first N episodes of each split only (`--episodes`), None for all."""
    command: str
    """The command that regenerates the page."""
    manifest: str
    """The manifest file as the page names it."""


@dataclass(frozen=True)
class Finding:
    claim: str
    paper: str
    ours: str
    verdict: str


# ---------------------------------------------------------------- numbers


class Numbers:
    """Lookups into the outcomes of one manifest."""

    def __init__(self, manifest: Manifest, outcomes: dict[tuple[str, str, str], Outcome]):
        self.manifest, self.outcomes = manifest, outcomes

    def entry(self, variant: str, navigator: str) -> AgentEntry | None:
        """The table entry of a variant and navigator: among the entries without a `recipe` (the
        tables compare action spaces trained one way), the first one the manifest lists without a
        `trainer` (the agent as shipped), else the first one."""
        entries = [e for e in self.manifest.agents if (e.variant, e.navigator, e.recipe) == (variant, navigator, "")]
        return next((e for e in entries if not e.trainer), entries[0] if entries else None)

    def outcome(self, entry: AgentEntry, split: str, instruction: str = GIVEN) -> Outcome | None:
        return self.outcomes.get((entry.key, split, instruction))

    def value(self, variant: str, navigator: str, split: str, key: str) -> float | None:
        entry = self.entry(variant, navigator)
        outcome = self.outcome(entry, split) if entry else None
        return metric(outcome, key) if isinstance(outcome, Measured) else None

    def family_mean(self, variants: tuple[str, ...], split: str, key: str) -> tuple[float | None, list[str]]:
        """Mean of `key` over the family's measured variants (continuous navigator) and their names."""
        found = [(v, self.value(v, "cn", split, key)) for v in variants]
        found = [(v, x) for v, x in found if x is not None]
        return (math.fsum(x for _, x in found) / len(found), [v for v, _ in found]) if found else (None, [])


def entry_label(entry: AgentEntry) -> str:
    """`WPN D/C + CN`, with the recipe when the entry names one: `WPN D/C (il-wpn-dc-wide) + CN`."""
    recipe = f" ({entry.recipe})" if entry.recipe else ""
    return f"{LABELS[entry.variant]}{recipe} + {NAVIGATOR_LABELS[entry.navigator]}"


def metric(outcome: Measured, key: str) -> float | None:
    """A value of a measured outcome; `speed` = TL / EET (m/s, None when EET is 0 or missing)."""
    if key == "speed":
        tl, eet = outcome.values.get("path_length"), outcome.values.get("eet")
        return tl / eet if tl is not None and eet else None
    return outcome.values.get(key)


def _cell(value: float | None, unit: str) -> str:
    """A table cell: fractions in % and other units as `eval` prints them; speeds with 3 decimals."""
    if value is None:
        return "-"
    return f"{value:.3f}" if unit == "m/s" else format_metric(value, "fraction" if unit == "fraction" else "m")


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.1f}%"


# ---------------------------------------------------------------- tables


def _metric_table(numbers: Numbers, rows: list[tuple[str, AgentEntry | None]], split: str, columns,
                  paper: PaperNumbers | None = None, paper_table: str = "") -> list[str]:
    """Markdown lines of a table: one row per (label, entry), the `columns`, then paper columns for
    each metric the paper's `paper_table` records on this split."""
    paper_metrics = []
    if paper is not None:
        recorded = {m for v in paper.tables.get(paper_table, {}).values() for m in v.get(split, {})}
        paper_metrics = [c for c in columns if c[3] in recorded]
    head = ["agent", *(c[1] for c in columns), "episodes", *(f"paper {c[3]}" for c in paper_metrics)]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for label, entry in rows:
        outcome = numbers.outcome(entry, split) if entry else None
        if isinstance(outcome, Measured):
            cells = [_cell(metric(outcome, c[0]), c[2]) for c in columns]
            skipped = outcome.values.get("num_skipped") or 0
            cells.append(f"{outcome.values.get('num_episodes')}" + (f" ({skipped} skipped)" if skipped else ""))
        else:
            status = outcome.status if isinstance(outcome, NotMeasured) else "not in the manifest"
            cells = [status] + ["-"] * len(columns)
        variant = entry.variant if entry else ""
        for c in paper_metrics:
            value = paper.value(paper_table, variant, split, c[3])
            cells.append("-" if value is None else f"{value:g}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def _paper_note(paper: PaperNumbers, table: str, what: str) -> str:
    if paper.recorded(table):
        return f"Paper columns: {what} of Krantz et al. (2021) on Matterport3D (R2R-CE), from `{PAPER_FILE_NAME}`."
    return (f"Paper columns: not recorded. {what} of Krantz et al. (2021) is not in `{PAPER_FILE_NAME}` (the project "
            "holds no copy of the paper's tables and writes none down from memory); numbers copied into that "
            "file appear beside ours on the next run.")


def table1(numbers: Numbers, paper: PaperNumbers, splits: list[str]) -> list[str]:
    lines = ["## Table 1: the six action spaces (continuous navigator)", ""]
    rows = [(LABELS[v], numbers.entry(v, "cn")) for v in VARIANTS if numbers.entry(v, "cn")]
    for split in splits:
        lines += [f"**{split}**", "", *_metric_table(numbers, rows, split, COLUMNS, paper, "table1"), ""]
    lines += [_paper_note(paper, "table1", "Table 1"), ""]
    return lines


def table2(numbers: Numbers, splits: list[str]) -> list[str]:
    lines = ["## Table 2: continuous (CN) and discrete (DN) navigator", "",
             ("The same checkpoints executed by the continuous navigator (one turn and one straight move per "
             "waypoint) and by the discrete one (the waypoint reached with 15 deg turns and 0.25 m steps). "
             "The paper's Table 2 numbers are not recorded in this project."), ""]
    rows = [(f"{LABELS[v]} + {NAVIGATOR_LABELS[n]}", numbers.entry(v, n)) for v in ("wpn-dc", "wpn-cc") for n in ("cn", "dn")]
    for split in splits:
        lines += [f"**{split}**", "", *_metric_table(numbers, rows, split, COLUMNS), ""]
    return lines


def table3(numbers: Numbers, paper: PaperNumbers, splits: list[str]) -> list[str]:
    lines = ["## Table 3: waypoint agents beside the low-level baselines", "",
             ("The baselines of VLN-CE (Krantz et al. 2020) that the manifest lists, CMA (the cross-modal attention "
              "agent) and Seq2Seq, act in the low-level action space (FORWARD 0.25 m, TURN 15 deg, STOP; EET from their "
              "executed actions by the rule of metrics.md) and are scored by the same evaluator; the waypoint agents "
              "use the continuous navigator."), ""]
    rows = [(LABELS.get(v, v), numbers.entry(v, "lowlevel")) for v in LOW_LEVEL_VARIANTS if numbers.entry(v, "lowlevel")]
    rows += [(LABELS[v], numbers.entry(v, "cn")) for v in VARIANTS if numbers.entry(v, "cn")]
    columns = (*COLUMNS[:8], SPEED)
    for split in splits:
        lines += [f"**{split}**", "", *_metric_table(numbers, rows, split, columns, paper, "table3"), ""]
    lines += [_paper_note(paper, "table3", "The leaderboard comparison (Table 3)"), ""]
    return lines


# ---------------------------------------------------------------- findings


def _ratio_verdict(ratio: float | None, band: tuple[float, float], better_below: bool) -> str:
    if ratio is None:
        return UNMEASURED
    if band[0] <= ratio <= band[1]:
        return HOLDS
    return DIRECTION if (ratio < 1) == better_below and ratio != 1 else FAILS


def _families(numbers: Numbers, split: str, key: str) -> tuple[float | None, float | None, str]:
    wpn, wpn_names = numbers.family_mean(WPN, split, key)
    hpn, hpn_names = numbers.family_mean(HPN, split, key)
    names = f"WPN = mean of {', '.join(LABELS[v] for v in wpn_names) or 'none'}; HPN = mean of {', '.join(LABELS[v] for v in hpn_names) or 'none'}"
    return wpn, hpn, names


def _eet_finding(numbers: Numbers, split: str) -> Finding:
    wpn, hpn, names = _families(numbers, split, "eet")
    ratio = wpn / hpn if wpn is not None and hpn else None
    ours = UNMEASURED if ratio is None else f"EET {wpn:.1f} s vs {hpn:.1f} s: ratio {ratio:.2f} ({names})"
    return Finding("WPN trajectories take about half of HPN's execution time (EET)", "about 0.5", ours,
                   _ratio_verdict(ratio, EET_RATIO_BAND, better_below=True))


def _sct_finding(numbers: Numbers, split: str) -> Finding:
    wpn, hpn, names = _families(numbers, split, "sct")
    if wpn is None or hpn is None:
        return Finding("WPN's SCT is about twice HPN's", "about 2", UNMEASURED, UNMEASURED)
    if hpn == 0:
        verdict, ratio_text = (DIRECTION if wpn > 0 else FAILS), "HPN SCT is 0"
    else:
        ratio = wpn / hpn
        verdict, ratio_text = _ratio_verdict(ratio, SCT_RATIO_BAND, better_below=False), f"ratio {ratio:.2f}"
    return Finding("WPN's SCT is about twice HPN's", "about 2",
                   f"SCT {_pct(wpn)} vs {_pct(hpn)}: {ratio_text} ({names})", verdict)


def _hpn_navigates_better(numbers: Numbers, split: str) -> Finding:
    parts, results = [], []
    for key, name in (("success", "SR"), ("spl", "SPL")):
        wpn, hpn, names = _families(numbers, split, key)
        if wpn is None or hpn is None:
            continue
        results.append(hpn >= wpn)
        parts.append(f"{name} HPN {_pct(hpn)} vs WPN {_pct(wpn)}")
    claim = "HPN's SR and SPL are at least WPN's (lower-level actions approximate shortest paths better)"
    if not results:
        return Finding(claim, "HPN >= WPN", UNMEASURED, UNMEASURED)
    verdict = HOLDS if all(results) and len(results) == 2 else FAILS if not any(results) else PARTLY
    return Finding(claim, "HPN >= WPN", "; ".join(parts) + f" ({names})", verdict)


def _continuous_offsets(numbers: Numbers, split: str) -> Finding:
    pairs = (("wpn-dc", "wpn-dd"), ("wpn-dc", "wpn-d-"), ("hpn-c", "hpn--"))
    parts, results = [], []
    for better, other in pairs:
        a, b = numbers.value(better, "cn", split, "spl"), numbers.value(other, "cn", split, "spl")
        if a is None or b is None:
            continue
        results.append(a > b)
        parts.append(f"{LABELS[better]} {_pct(a)} vs {LABELS[other]} {_pct(b)}")
    claim = "Continuous offsets beat discrete and fixed ones (SPL, same distance head)"
    if not results:
        return Finding(claim, "continuous > discrete, fixed", UNMEASURED, UNMEASURED)
    verdict = HOLDS if all(results) else FAILS if not any(results) else PARTLY
    return Finding(claim, "continuous > discrete, fixed", "SPL " + "; ".join(parts), verdict)


def _dn_cost(numbers: Numbers, split: str) -> Finding:
    parts, verdicts = [], []
    for variant in ("wpn-dc", "wpn-cc"):
        cn, dn = numbers.value(variant, "cn", split, "spl"), numbers.value(variant, "dn", split, "spl")
        if cn is None or dn is None:
            continue
        cost = 100 * (cn - dn)
        verdicts.append(HOLDS if DN_COST_BAND[0] <= cost <= DN_COST_BAND[1] else DIRECTION if cost > 0 else FAILS)
        parts.append(f"{LABELS[variant]}: SPL CN {_pct(cn)} - DN {_pct(dn)} = {cost:.1f} points")
    claim = "The discrete navigator costs 1-2 SPL points against the continuous one"
    if not verdicts:
        return Finding(claim, "1-2 points", UNMEASURED, UNMEASURED)
    verdict = verdicts[0] if len(set(verdicts)) == 1 else PARTLY
    return Finding(claim, "1-2 points", "; ".join(parts), verdict)


def _speed(numbers: Numbers, split: str) -> Finding:
    wpn, hpn, names = _families(numbers, split, "speed")
    claim = "Waypoint (WPN) trajectories are executed faster than HPN's: higher average speed TL/EET"
    if wpn is None or hpn is None:
        return Finding(claim, "WPN > HPN", UNMEASURED, UNMEASURED)
    cma = numbers.value("cma", "lowlevel", split, "speed")
    extra = f"; CMA {cma:.3f} m/s" if cma is not None else ""
    return Finding(claim, "WPN > HPN", f"{wpn:.3f} vs {hpn:.3f} m/s{extra} ({names})", HOLDS if wpn > hpn else FAILS)


FINDINGS: tuple[Callable[[Numbers, str], Finding], ...] = (
    _eet_finding, _sct_finding, _hpn_navigates_better, _continuous_offsets, _dn_cost, _speed)
"""The paper's findings, each checked from the numbers of one split."""


def findings(numbers: Numbers, split: str) -> list[Finding]:
    return [check(numbers, split) for check in FINDINGS]


def findings_section(numbers: Numbers, split: str) -> list[str]:
    lines = [f"## The paper's findings on {split}", "",
             ("Each finding of Krantz et al. (2021), checked with the numbers above (continuous navigator, the first "
             "seed of each variant; WPN and HPN are the means over the family's variants that have numbers). "
             "Verdicts: *holds*; *holds in direction only* (the sign as in the paper, the size outside the band "
             "below); *partly holds* (some of the comparisons); *does not hold*; *not measured* (an agent is missing)."),
             "", "| finding | paper | ours | verdict |", "|---|---|---|---|"]
    lines += [f"| {f.claim} | {f.paper} | {f.ours} | {f.verdict} |" for f in findings(numbers, split)]
    lines += ["", (f"Bands: EET ratio {EET_RATIO_BAND[0]}-{EET_RATIO_BAND[1]} is \"about half\"; SCT ratio "
              f"{SCT_RATIO_BAND[0]}-{SCT_RATIO_BAND[1]} is \"about twice\"; a DN cost of {DN_COST_BAND[0]}-{DN_COST_BAND[1]} "
              "SPL points is \"1-2 points\"."), ""]
    return lines


# ---------------------------------------------------------------- seeds and ablations


def recipes_section(numbers: Numbers, splits: list[str]) -> list[str]:
    """The agents trained by another recipe (entries with a `recipe`, without a trainer) beside
    the tables' agents of the same variant and navigator (every seed listed without a recipe or
    a trainer). Empty when no entry names a recipe."""
    agents = numbers.manifest.agents
    pairs = list(dict.fromkeys((e.variant, e.navigator) for e in agents if e.recipe and not e.trainer))
    if not pairs:
        return []
    rows = []
    for variant, navigator in pairs:
        same = [e for e in agents if (e.variant, e.navigator) == (variant, navigator) and not e.trainer]
        rows += [(f"{LABELS[variant]} + {NAVIGATOR_LABELS[navigator]}, {e.recipe or 'as in the tables'}, seed {e.seed}", e)
                 for e in sorted(same, key=lambda e: bool(e.recipe))]
    lines = ["## Training recipes", "",
             ("Agents of the same action space trained by another recipe (the config named in each row, "
              "docs/training.md) beside the agents of the tables, same evaluation and episodes."), ""]
    for split in splits:
        lines += [f"**{split}**", "", *_metric_table(numbers, rows, split, COLUMNS), ""]
    return lines


def seeds_section(numbers: Numbers, splits: list[str]) -> list[str]:
    groups: dict[tuple[str, str, str, str], list[AgentEntry]] = {}
    for entry in numbers.manifest.agents:
        groups.setdefault((entry.variant, entry.recipe, entry.navigator, entry.trainer), []).append(entry)
    lines = ["## Seed spread", ""]
    rows = []
    for entries in groups.values():
        if len(entries) < 2:
            continue
        for split in splits:
            measured = [(e.seed, numbers.outcome(e, split)) for e in entries]
            measured = [(s, o) for s, o in measured if isinstance(o, Measured)]
            label = entry_label(entries[0])
            if len(measured) < 2:
                missing = ", ".join(str(e.seed) for e in entries if not isinstance(numbers.outcome(e, split), Measured))
                rows.append(f"| {label} | {split} | seeds without numbers: {missing} | - | - |")
                continue
            sr = [metric(o, "success") for _, o in measured]
            spl = [metric(o, "spl") for _, o in measured]
            per_seed = "; ".join(f"seed {s}: SR {_pct(metric(o, 'success'))}, SPL {_pct(metric(o, 'spl'))}" for s, o in measured)
            rows.append(f"| {label} | {split} | {per_seed} | {100 * (max(sr) - min(sr)):.1f} | {100 * (max(spl) - min(spl)):.1f} |")
    if not rows:
        return lines + ["No agent of the manifest is listed with two seeds.", ""]
    return lines + ["| agent | split | per seed | SR range (points) | SPL range (points) |", "|---|---|---|---|---|", *rows, ""]


STAGE_KEYS = (("success", "SR", "fraction"), ("spl", "SPL", "fraction"), ("distance_to_goal", "NE", "m"),
              ("eet", "EET", "s"), ("sct", "SCT", "fraction"))
"""(key, name, unit) of the IL / PPO comparison."""


def stages_section(numbers: Numbers, splits: list[str]) -> list[str]:
    """IL against PPO fine-tuning, for each variant, navigator and seed with an agent entry that
    names a trainer: the measured agent of each trainer side by side, an entry's trainer being the
    one it names or, without one, the one its checkpoint records (so the shipped agent is either
    side, whichever trainer wrote it)."""
    rows = []
    groups: dict[tuple[str, str, str, int], list[AgentEntry]] = {}
    for entry in numbers.manifest.agents:
        groups.setdefault((entry.variant, entry.recipe, entry.navigator, entry.seed), []).append(entry)
    for entries in groups.values():
        if not any(e.trainer for e in entries):
            continue
        label = f"{entry_label(entries[0])}, seed {entries[0].seed}"
        for split in splits:
            by_trainer: dict[str, Measured] = {}
            for entry in entries:
                outcome = numbers.outcome(entry, split)
                if isinstance(outcome, Measured):
                    by_trainer.setdefault(entry.trainer or outcome.trainer, outcome)
            a, b = by_trainer.get("il"), by_trainer.get("ppo")
            if a is None or b is None:
                missing = " and ".join(name for name, o in (("IL", a), ("PPO", b)) if o is None)
                rows.append(f"| {label} | {split} | no numbers for the {missing} agent |" + " - |" * len(STAGE_KEYS))
                continue
            cells = []
            for key, _, unit in STAGE_KEYS:
                x, y = metric(a, key), metric(b, key)
                delta = "-" if x is None or y is None else (f"{100 * (y - x):+.1f}" if unit == "fraction" else f"{y - x:+.2f}")
                cells.append(f"{_cell(x, unit)} -> {_cell(y, unit)} ({delta})")
            rows.append(f"| {label} | {split} | IL -> PPO | " + " | ".join(cells) + " |")
    if not rows:
        return []
    head = " | ".join(f"{name} ({'%' if unit == 'fraction' else unit})" for _, name, unit in STAGE_KEYS)
    return ["## What PPO fine-tuning adds over IL", "",
            ("The same agent after imitation learning (DAgger) and after DD-PPO fine-tuning from those weights, same "
            "evaluation and episodes; each cell IL -> PPO (change; points for %)."), "",
            f"| agent | split | stages | {head} |", "|---|---|---" + "|---" * len(STAGE_KEYS) + "|", *rows, ""]


def ablations_section(numbers: Numbers) -> list[str]:
    manifest = numbers.manifest
    entry = manifest.ablated_entry()
    if entry is None or not manifest.ablations.instructions:
        return []
    label = entry_label(entry)
    lines = [f"## Instruction ablations of {label}", "",
             ("The same agent given its episode's instruction, every token replaced by padding, or the "
             "instruction of another path in the same scene (`waypoint-vln eval --instruction padding|other-path`, "
             "eval/ablation.py). An agent that follows the words keeps at most a third of its SR without them."), "",
             "| split | instruction | SR (%) | SPL (%) | NE (m) | TL (m) | SR / SR given | at most 1/3 |",
             "|---|---|---|---|---|---|---|---|"]
    for split in manifest.ablations.splits:
        given = numbers.outcome(entry, split)
        base = metric(given, "success") if isinstance(given, Measured) else None
        for instruction in (GIVEN, *manifest.ablations.instructions):
            outcome = numbers.outcome(entry, split, instruction)
            if not isinstance(outcome, Measured):
                status = outcome.status if isinstance(outcome, NotMeasured) else "not measured"
                lines.append(f"| {split} | {instruction} | {status} | - | - | - | - | - |")
                continue
            sr = metric(outcome, "success")
            share = sr / base if base else None
            verdict = "-" if instruction == GIVEN or share is None else ("yes" if share <= ABLATION_TARGET else "no")
            lines.append(f"| {split} | {instruction} | {_cell(sr, 'fraction')} | {_cell(metric(outcome, 'spl'), 'fraction')} | "
                         f"{_cell(metric(outcome, 'distance_to_goal'), 'm')} | {_cell(metric(outcome, 'path_length'), 'm')} | "
                         f"{'-' if share is None else f'{share:.2f}'} | {verdict} |")
    return lines + [""]


def _fit_row(label: str, outcome: Outcome | None, sct_note: str | None = None) -> str:
    """A row of the fit table: the run's SR, SPL, OS, NE, SCT (or `sct_note`) and breakdown."""
    if not isinstance(outcome, Measured):
        status = outcome.status if isinstance(outcome, NotMeasured) else UNMEASURED
        return f"| {label} | {status} |" + " - |" * 10
    v, b = outcome.values, outcome.breakdown
    cells = [str(v.get("num_episodes")), *(_cell(v.get(k), "fraction") for k in ("success", "spl", "oracle_success")),
             _cell(v.get("distance_to_goal"), "m"), sct_note or _cell(v.get("sct"), "fraction")]
    if b is None:
        cells += ["-"] * 5
    else:
        cells += [_cell(b.near_miss, "fraction"), _cell(b.never_within, "fraction"), _cell(b.step_limit, "fraction"),
                  f"{_cell(b.cross_floor_sr, 'fraction')} ({b.cross_floor})", f"{_cell(b.same_floor_sr, 'fraction')} ({b.same_floor})"]
    return f"| {label} | " + " | ".join(cells) + " |"


def fit_verdict(sample: Outcome | None, split: str, reference: Outcome | None, sample_label: str) -> str:
    """The sentence under the fit table: the sample's SR against `split`'s (`FIT_GAP_POINTS`), then
    `split`'s failure shares and its SR across storeys against on one."""
    if not (isinstance(sample, Measured) and isinstance(reference, Measured)):
        missing = sample_label if not isinstance(sample, Measured) else split
        return f"Verdict: {UNMEASURED} (no numbers for the {missing} run)."
    train, val = metric(sample, "success"), metric(reference, "success")
    if train is None or val is None:
        return f"Verdict: {UNMEASURED} (no SR)."
    gap = 100 * (train - val)
    fits = (f"at most {FIT_GAP_POINTS:g} above): the agent underfits: it fails in the houses and on the paths it was "
            "trained in about as often as in unseen houses, so what limits it is what it learned, not generalisation "
            "to new houses"
            if gap <= FIT_GAP_POINTS else
            f"more than {FIT_GAP_POINTS:g} above): the agent overfits: it does better in the houses and on the paths it "
            "was trained in than in unseen houses, so what limits it is generalisation")
    b = reference.breakdown
    failures = ("" if b is None else
                f"; on {split}, {_pct(b.never_within)} of the episodes never come within the success radius, "
                f"{_pct(b.near_miss)} come within it without succeeding, and SR is {_pct(b.cross_floor_sr)} across "
                f"storeys against {_pct(b.same_floor_sr)} on one")
    return (f"Verdict: {sample_label} SR {_pct(train)} against {split} SR {_pct(val)} ({gap:+.1f} points, "
            f"{fits}{failures}.")


def fit_section(numbers: Numbers, max_episodes: int | None) -> list[str]:
    """What limits the manifest's `fit` agent: its training-split sample beside its rows on the
    manifest's splits, with the failure breakdown of each run (`reproduce.breakdown`), and the
    verdict (`fit_verdict`). Empty without `fit`."""
    manifest = numbers.manifest
    fit, entry = manifest.fit, manifest.fit_entry()
    if fit is None or entry is None:
        return []
    label = entry_label(entry)
    radius = f"{EvalConfig().success_distance:g} m"
    sample_label = f"{fit.split} sample"
    sample = numbers.outcome(entry, fit.run_name(max_episodes))
    lines = [f"## What limits {label}", "",
             (f"The agent `{entry.key}` on a sample of {fit.sample_size(max_episodes)} episodes of its "
              f"{fit.split} split spread over all the split's scenes (`{fit.run_name(max_episodes)}`: the split grouped by "
              "scene, cut into equal stretches, the middle episode of each; `waypoint-vln eval --sample K`), beside its "
              "rows on the validation splits. The sample is of the whole split: a DAgger schedule that collects a "
              "sample of the split each round has visited only some of these episodes, but every house and most "
              "paths (each path has several instructions). A training-sample SR well above the validation SR means the "
              "agent overfits to its houses; about the same means it does not even do better where it was trained "
              "(it underfits). "
              "SCT is not computed for the sample: T needs an RRT* plan per path, many times the cost of running the "
              "agent on the episode ([metrics.md](metrics.md), \"T and SCT\"), so the sample runs without it "
              "(`--no-sct`). "
              f"Columns: SR, SPL, OS, NE as in the tables; *within {radius}, no success*: episodes that came within the "
              f"success radius ({radius}) at some pose of the trace but did not end as a success (stopped outside it or "
              f"ran out of steps; OS without SR); *never within {radius}*: no pose within the radius (SR + these two = "
              "100%); *step limit*: episodes that did not end by STOP (truncated at the env's step limit), across the "
              f"three; *SR cross-floor* / *SR same-floor*: SR over the episodes whose goal is more / not more than "
              f"{STOREY_APART:g} m above or below the start (different storeys), their count in brackets; "
              "definitions: [metrics.md](metrics.md), \"Failure breakdown\"."), "",
             (f"| run | episodes | SR (%) | SPL (%) | OS (%) | NE (m) | SCT (%) | within {radius}, no success (%) | "
              f"never within {radius} (%) | step limit (%) | SR cross-floor (%) (episodes) | SR same-floor (%) (episodes) |"),
             "|---" * 12 + "|",
             _fit_row(sample_label, sample, "not computed")]
    lines += [_fit_row(split, numbers.outcome(entry, split)) for split in manifest.splits]
    reference = "val_unseen" if "val_unseen" in manifest.splits else manifest.splits[-1]
    lines += ["", fit_verdict(sample, reference, numbers.outcome(entry, reference), sample_label), ""]
    return lines + (decisions_table(numbers, entry, max_episodes) if fit.decision_episodes else [])


DECISION_COLUMNS = (("frame_accuracy", "Pano choice = expert's (%)"), ("heading_within_30", "heading within 30 deg (%)"),
                    ("first_heading_within_30", "first step within 30 deg (%)"),
                    ("median_heading_error_deg", "median heading error (deg)"), ("stop_recall", "STOP recall (%)"),
                    ("stop_precision", "STOP precision (%)"))
"""(key, header) of the decision-quality table (`train.decisions.DecisionQuality`)."""


def decisions_table(numbers: Numbers, entry: AgentEntry, max_episodes: int | None) -> list[str]:
    """The fit agent's decision quality on the expert's trajectories, with the instruction and
    with padding, and the sentence of what the instruction changes."""
    fit = numbers.manifest.fit
    name = fit.decision_run_name(max_episodes)
    lines = ["### Each decision on the expert's own trajectories", "",
             (f"The same agent fed the observations of the expert's path on {fit.decision_sample_size(max_episodes)} "
              f"episodes of {fit.decision_split} spread over its scenes (`{name}`; teacher forcing: nothing the agent "
              "proposes is executed), its most probable action at every step against the expert's: the Pano choice "
              "(12 frames or STOP) the same; over the steps where both move, the heading (frame + offset) within 30 "
              "degrees of the expert's, on all of them and on each episode's first step; STOP recall (the expert stops, "
              "so does the agent) and precision (the agent stops, so does the expert). Each choice is made in the "
              "expert's state, so errors do not add up along an episode as they do in the tables. Definitions: "
              "[metrics.md](metrics.md), \"Decision quality\"."), "",
             "| instruction | episodes | steps | " + " | ".join(h for _, h in DECISION_COLUMNS) + " |",
             "|---|---|---" + "|---" * len(DECISION_COLUMNS) + "|"]
    measured = {}
    for instruction in DECISION_INSTRUCTIONS:
        outcome = numbers.outcome(entry, name, instruction)
        if not isinstance(outcome, Measured):
            status = outcome.status if isinstance(outcome, NotMeasured) else UNMEASURED
            lines.append(f"| {instruction} | {status} |" + " - |" * (len(DECISION_COLUMNS) + 1))
            continue
        measured[instruction] = v = outcome.values
        cells = [f"{v[k]:.1f}" if k.endswith("_deg") and v[k] is not None else _cell(v[k], "fraction")
                 for k, _ in DECISION_COLUMNS]
        lines.append(f"| {instruction} | {v['episodes']} | {v['steps']} | " + " | ".join(cells) + " |")
    if len(measured) == 2:
        def change(key: str) -> str:
            a, b = measured["padding"][key], measured["given"][key]
            return "-" if a is None or b is None else f"{100 * (b - a):+.1f}"
        lines += ["", (f"The instruction changes the first step's heading within 30 deg by {change('first_heading_within_30')} "
                       f"points, every moving step's by {change('heading_within_30')}, STOP recall by "
                       f"{change('stop_recall')} and STOP precision by {change('stop_precision')} (given minus padding).")]
    return lines + [""]


def unmeasured_section(numbers: Numbers) -> list[str]:
    """Why each entry without numbers has none (one line per entry and reason)."""
    reasons: dict[tuple[str, str], list[str]] = {}
    for (key, split, instruction), outcome in numbers.outcomes.items():
        if isinstance(outcome, NotMeasured):
            runs = reasons.setdefault((key, f"{outcome.status}: {outcome.reason}"), [])
            runs.append(split if instruction == GIVEN else f"{split} ({instruction})")
    if not reasons:
        return []
    return ["## Agents without numbers", "",
            *(f"- `{key}` ({', '.join(runs)}): {reason}" for (key, reason), runs in reasons.items()), ""]


# ---------------------------------------------------------------- the page


def render_results(manifest: Manifest, outcomes: dict[tuple[str, str, str], Outcome], paper: PaperNumbers,
                   context: Context) -> str:
    """The whole results page (module docstring)."""
    numbers = Numbers(manifest, outcomes)
    splits = list(manifest.splits)
    scope = "every episode" if context.max_episodes is None else f"the first {context.max_episodes} episodes"
    data = f"`{context.profile}`" if context.profile else f"`{context.data}`"
    version = ("benchmark version not recorded in its split files" if context.benchmark_version is None
               else f"benchmark version {context.benchmark_version}")
    lines = [
        "# Results: the paper's tables on the built-in benchmark", "",
        (f"Generated by `{context.command}` from the manifest `{context.manifest}` (the agents, their checkpoints "
         "and seeds); do not edit by hand: rerunning the command rewrites this file from the evaluations, reusing "
         "the finished ones."), "",
        (f"Data: {data} ({version}), {scope} of each split; the evaluator of "
        f"`waypoint-vln eval` (sliding on, pose trace `{EvalConfig().trace}`, motion model `{manifest.robot}`, RRT* {manifest.rrt_iterations} iterations "
        "for T), the mode of every distribution. Definitions of TL, NE, OS, SR, SPL, EET, T and SCT: "
        "[metrics.md](metrics.md). *actions / episode*: mean agent steps per episode, STOP included (waypoints "
        "for waypoint agents, low-level actions for CMA); *waypoint distance*: mean predicted distance `r` (metres) "
        "over every waypoint step of the scored episodes (STOP excluded); *speed*: TL / EET in m/s; *episodes*: "
        "scored episodes (skipped ones, which cannot run on their scene, listed by the run's summary.json)."), "",
    ]
    lines += table1(numbers, paper, splits)
    lines += table2(numbers, splits)
    lines += table3(numbers, paper, splits)
    lines += findings_section(numbers, "val_unseen" if "val_unseen" in splits else splits[-1])
    lines += recipes_section(numbers, splits)
    lines += seeds_section(numbers, splits)
    lines += stages_section(numbers, splits)
    lines += ablations_section(numbers)
    lines += fit_section(numbers, context.max_episodes)
    lines += unmeasured_section(numbers)
    return "\n".join(lines).rstrip("\n") + "\n"
