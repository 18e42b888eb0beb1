"""The reproduction manifest: which agents `waypoint-vln reproduce` evaluates, on what, and how.

A manifest is a YAML file (the shipped one: `waypoint_vln/configs/reproduce/reproduce.yaml`,
`--manifest reproduce`) read into `Manifest`:

```yaml
data: data/standard            # benchmark directory
splits: [val_seen, val_unseen]
workers: 2
robot: locobot-movebase        # motion model of EET / SCT
rrt_iterations: 1500           # RRT* iterations per episode (T, SCT)
agents:                        # one entry per trained agent and navigator
  - {variant: wpn-dc, checkpoint: pkg:agents/wpn-dc.pt, navigator: cn, seed: 0}
  - {variant: wpn-dc, checkpoint: pkg:agents/wpn-dc-wide.pt, navigator: cn, seed: 0, recipe: il-wpn-dc-wide}
ablations:                     # instruction ablations of one agent (eval/ablation.py)
  variant: wpn-dc
  navigator: cn
  seed: 0
  recipe: il-wpn-dc-wide       # optional: the entry with this recipe
  splits: [val_unseen]
  instructions: [padding, other-path]
fit:                           # optional: does the agent fit its training data? (tables.fit_section)
  variant: wpn-dc
  navigator: cn
  seed: 0
  recipe: il-wpn-dc-wide
  split: train
  episodes: 600
  decision_split: val_unseen   # its choices on the expert's trajectories (train.decisions)
  decision_episodes: 300       # 0: no decision check
```

`variant` is a paper variant (`models.variants.VARIANTS`) or a low-level baseline (`cma`, ...);
`checkpoint` a path or `pkg:agents/NAME.pt` (a shipped agent, `reproduce.shipped`); `navigator`
`cn` / `dn` for waypoint agents, `lowlevel` for low-level ones; `seed` the training seed the
checkpoint must record (two entries that differ only in seed give the seed spread); `trainer`
(optional, `il` / `ppo`) the trainer it must record: an entry with a trainer beside the same
agent without one gives the IL / PPO comparison (the entry without a trainer counts as the
trainer its checkpoint records: the IL agent before its PPO fine-tuning, or the PPO agent beside
a shipped IL one). `recipe` (optional) names the training recipe (a config name, e.g.
`il-wpn-dc-wide`) of an agent trained otherwise than the tables' agents: Tables 1-3 compare the
action spaces trained one way, so they show, for each variant and navigator, the first entry
listed without a trainer and without a recipe; an entry with a recipe is a row of the recipes
section beside that table agent (`tables.recipes_section`), of the seed spread (grouped by
recipe) and may be the agent of the ablations and the fit check.

`ablations` and `fit` name an agent entry by variant, navigator, seed and recipe (empty: none):
the first one listed with those and no trainer (`Manifest.agent_entry`). `fit` evaluates it on `episodes` episodes of
`split` (`train`, `val_seen` or `val_unseen`: a split with goals) spread over the split's scenes
(`data.episodes.spread_sample`: deterministic, no seed), without T / SCT, for the page's
section on what limits the agent; without `fit` there is no such section. A waypoint agent's
fit check also measures its decision quality (`train.decisions`: each choice on the expert's own
trajectories, with the instruction and with it replaced by padding) on `decision_episodes`
episodes of `decision_split` spread over its scenes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from waypoint_vln.config import ConfigError, load_config
from waypoint_vln.eval.ablation import INSTRUCTIONS
from waypoint_vln.models.variants import BASELINES, VARIANTS
from waypoint_vln.train.config import SHIPPED_CONFIGS_DIR, config_path

SHIPPED_MANIFESTS_DIR = SHIPPED_CONFIGS_DIR / "reproduce"
"""Where `--manifest NAME` finds a shipped manifest (`NAME.yaml`)."""
LOW_LEVEL_VARIANTS = tuple(BASELINES)
"""The prior-work baselines (`models.variants.BASELINES`: `cma`, ...), in the low-level action
space (FORWARD 0.25 m, TURN 15 deg, STOP)."""
VARIANT_NAMES = (*VARIANTS, *LOW_LEVEL_VARIANTS)
WAYPOINT_NAVIGATORS = ("cn", "dn")
LOW_LEVEL_NAVIGATOR = "lowlevel"
TRAINERS = ("", "il", "ppo")
"""`AgentEntry.trainer` values ('' = any)."""
RECIPE_PATTERN = re.compile(r"[a-z0-9][a-z0-9-]*")
"""What `AgentEntry.recipe` may be (it is part of the entry's folder name)."""
FIT_SPLITS = ("train", "val_seen", "val_unseen")
"""Splits `fit` may sample: those with goals (the test split has none to score)."""


@dataclass(frozen=True)
class AgentEntry:
    """One trained agent evaluated with one navigator (a row of the tables)."""

    variant: str = ""
    """A paper variant (`wpn-dc`, ...) or a low-level one (`cma`)."""
    checkpoint: str = ""
    """Checkpoint path, or `pkg:agents/NAME.pt` for a shipped agent."""
    navigator: str = "cn"
    """`cn` or `dn` for waypoint variants; `lowlevel` for low-level ones."""
    seed: int = 0
    """Training seed (checked against the checkpoint's)."""
    trainer: str = ""
    """The trainer the checkpoint must record (`il` or `ppo`); empty: any. An entry with a trainer
    beside one without is the other training stage of the same agent (the IL / PPO comparison)."""
    recipe: str = ""
    """The training recipe (a config name such as `il-wpn-dc-wide`) when the agent was trained
    otherwise than the tables' agents; empty: the tables' recipe (module docstring)."""

    @property
    def key(self) -> str:
        """Folder name of the entry's evaluations:
        `<variant>[-<recipe>]-<navigator>-seed<seed>[-<trainer>]`."""
        recipe = f"-{self.recipe}" if self.recipe else ""
        return f"{self.variant}{recipe}-{self.navigator}-seed{self.seed}" + (f"-{self.trainer}" if self.trainer else "")

    def validate(self, where: str) -> None:
        if self.variant not in VARIANT_NAMES:
            raise ConfigError(f"{where}: variant {self.variant!r}: expected one of {', '.join(VARIANT_NAMES)}")
        if not self.checkpoint:
            raise ConfigError(f"{where}: checkpoint: give a path or pkg:agents/NAME.pt")
        allowed = (LOW_LEVEL_NAVIGATOR,) if self.variant in LOW_LEVEL_VARIANTS else WAYPOINT_NAVIGATORS
        if self.navigator not in allowed:
            raise ConfigError(f"{where}: navigator {self.navigator!r}: variant {self.variant} takes {' or '.join(allowed)}")
        if self.trainer not in TRAINERS:
            raise ConfigError(f"{where}: trainer {self.trainer!r}: expected il, ppo or none")
        if self.recipe and not RECIPE_PATTERN.fullmatch(self.recipe):
            raise ConfigError(f"{where}: recipe {self.recipe!r}: expected a config name of lower-case letters, digits and '-'")


@dataclass(frozen=True)
class Ablations:
    """Instruction ablations of the agent entry with this variant, navigator and seed."""

    variant: str = "wpn-dc"
    navigator: str = "cn"
    seed: int = 0
    recipe: str = ""
    """The entry's recipe (`AgentEntry.recipe`; empty: the tables' agent)."""
    splits: list[str] = field(default_factory=lambda: ["val_unseen"])
    instructions: list[str] = field(default_factory=lambda: ["padding", "other-path"])
    """Ablations (eval/ablation.py), `given` excluded (that is the agent's own row)."""


def sample_run_name(split: str, episodes: int) -> str:
    """The name of the evaluation of a sample of `episodes` episodes of `split`: its run folder
    below the entry's and its split in the outcomes, `<split>-sample<episodes>`."""
    return f"{split}-sample{episodes}"


@dataclass(frozen=True)
class Fit:
    """The fit check (module docstring): the agent entry with this variant, navigator and seed on
    a sample of `episodes` episodes of `split`, normally the split it was trained on (`train`):
    the page reads the sample's SR as the agent's fit to its training data."""

    variant: str = "wpn-dc"
    navigator: str = "cn"
    seed: int = 0
    recipe: str = ""
    """The entry's recipe (`AgentEntry.recipe`; empty: the tables' agent)."""
    split: str = "train"
    episodes: int = 600
    decision_split: str = "val_unseen"
    """Split of the decision-quality check (`train.decisions`; a split with goals)."""
    decision_episodes: int = 300
    """Episodes of that check, spread over the split's scenes (`spread_sample`); 0: no check."""

    def sample_size(self, max_episodes: int | None = None) -> int:
        """Episodes of the sample: `episodes`, at most `max_episodes` (`reproduce --episodes N`)."""
        return self.episodes if max_episodes is None else min(self.episodes, max_episodes)

    def run_name(self, max_episodes: int | None = None) -> str:
        """`sample_run_name` of this sample."""
        return sample_run_name(self.split, self.sample_size(max_episodes))

    def decision_sample_size(self, max_episodes: int | None = None) -> int:
        """Episodes of the decision check: `decision_episodes`, at most `max_episodes`."""
        return self.decision_episodes if max_episodes is None else min(self.decision_episodes, max_episodes)

    def decision_run_name(self, max_episodes: int | None = None) -> str:
        """The decision check's folder below the entry's and its split in the outcomes:
        `<decision_split>-decisions<episodes>`."""
        return f"{self.decision_split}-decisions{self.decision_sample_size(max_episodes)}"

    def validate(self) -> None:
        if self.variant not in VARIANT_NAMES:
            raise ConfigError(f"fit.variant {self.variant!r}: expected one of {', '.join(VARIANT_NAMES)}")
        if self.split not in FIT_SPLITS:
            raise ConfigError(f"fit.split {self.split!r}: expected one of {', '.join(FIT_SPLITS)} (a split with goals)")
        if self.episodes < 1:
            raise ConfigError(f"fit.episodes {self.episodes!r}: expected a number of episodes >= 1")
        if self.decision_split not in FIT_SPLITS:
            raise ConfigError(f"fit.decision_split {self.decision_split!r}: expected one of {', '.join(FIT_SPLITS)} (a split with goals)")
        if self.decision_episodes < 0:
            raise ConfigError(f"fit.decision_episodes {self.decision_episodes!r}: expected a number of episodes >= 0")


@dataclass(frozen=True)
class Manifest:
    """What `waypoint-vln reproduce` evaluates (module docstring)."""

    data: str = "data/standard"
    splits: list[str] = field(default_factory=lambda: ["val_seen", "val_unseen"])
    workers: int = 2
    robot: str = "locobot-movebase"
    rrt_iterations: int = 1500
    agents: list[AgentEntry] = field(default_factory=list)
    ablations: Ablations = field(default_factory=Ablations)
    fit: Fit | None = None
    """The fit check (module docstring); None: none."""

    def validate(self) -> None:
        if not self.agents:
            raise ConfigError("agents: the manifest lists no agent")
        if not self.splits or self.workers < 1 or self.rrt_iterations < 1:
            raise ConfigError("splits must be non-empty, workers and rrt_iterations >= 1")
        for i, entry in enumerate(self.agents):
            entry.validate(f"agents[{i}]")
        keys = [e.key for e in self.agents]
        if len(set(keys)) != len(keys):
            raise ConfigError(f"agents: two entries have the same variant, navigator, seed and trainer ({keys})")
        bad = [i for i in self.ablations.instructions if i not in INSTRUCTIONS or i == "given"]
        if bad:
            raise ConfigError(f"ablations.instructions: {bad}: expected ablations among {', '.join(INSTRUCTIONS[1:])}")
        if self.ablations.instructions and self.ablated_entry() is None:
            raise ConfigError(f"ablations: no agent entry {self.ablations.variant} with navigator "
                              f"{self.ablations.navigator}, seed {self.ablations.seed} and recipe {self.ablations.recipe!r}")
        if self.fit is not None:
            self.fit.validate()
            if self.fit_entry() is None:
                raise ConfigError(f"fit: no agent entry {self.fit.variant} with navigator {self.fit.navigator}, "
                                  f"seed {self.fit.seed} and recipe {self.fit.recipe!r} (and no trainer)")

    def agent_entry(self, variant: str, navigator: str, seed: int, recipe: str = "") -> AgentEntry | None:
        """The first agent entry with this variant, navigator, seed and recipe and no trainer, or None."""
        wanted = (variant, navigator, seed, recipe)
        return next((e for e in self.agents if (e.variant, e.navigator, e.seed, e.recipe) == wanted and not e.trainer), None)

    def ablated_entry(self) -> AgentEntry | None:
        """The agent entry the ablations run on (None when the manifest has none such)."""
        a = self.ablations
        return self.agent_entry(a.variant, a.navigator, a.seed, a.recipe)

    def fit_entry(self) -> AgentEntry | None:
        """The agent entry of the fit check (None without `fit` or such an entry)."""
        f = self.fit
        return None if f is None else self.agent_entry(f.variant, f.navigator, f.seed, f.recipe)


def load_manifest(name_or_path: str | Path) -> Manifest:
    """The validated manifest of a YAML file or shipped name (`reproduce`)."""
    return load_config(Manifest, config_path(name_or_path, SHIPPED_MANIFESTS_DIR))
