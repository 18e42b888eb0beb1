"""Training configs: the trainer, imitation learning and PPO dataclasses, and the experiment that
composes them with the simulator, env and model configs (two levels deep: `ppo.clip`, `model.offset`).

Shipped configs live in the package (`waypoint_vln/configs/`, also `configs/` in a clone): a base
per family (`base-ppo.yaml`, `base-il.yaml`) and one small overlay per variant or recipe. Load one
by name or path with `load_experiment("wpn-dc", ["ppo.lr=1e-4"])`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

from waypoint_vln.config import ConfigError, load_config
from waypoint_vln.env.base import EnvConfig
from waypoint_vln.models.wpn import ModelConfig
from waypoint_vln.sim.simulator import SimConfig


@dataclass(frozen=True)
class TrainConfig:
    """What every trainer shares."""

    algorithm: str = "ppo"
    """`il` (imitation learning, teacher forcing or DAgger) or `ppo` (DD-PPO)."""
    num_envs: int = 4
    """Environments per process (rank); the paper uses 4 per GPU worker."""
    vector_workers: int = 0
    """PPO: worker processes for those envs (0 steps them in the training process). IL collects
    in-process (the expert needs each env's simulator)."""
    split: str = "train"
    """Split the agent is trained on."""
    split_episodes: int = 0
    """Train on the first N episodes of `split` only (0 = all; overfitting checks, debugging)."""
    eval_split: str = "val_unseen"
    """Split of the periodic evaluation; the best checkpoint by its SPL is kept."""
    eval_episodes: int = 0
    """Episodes of `eval_split` per periodic evaluation, spread over its scenes
    (`data.episodes.spread_sample`: the split's first episodes are often all of one scene); 0 = all."""
    eval_interval: int = 50
    """Updates (PPO) or epochs / DAgger iterations (IL) between evaluations; 0 = only at the end."""
    checkpoint_interval: int = 50
    """Updates (PPO) or epochs (IL) between checkpoints (`latest.pt`); 0 = only at the end."""
    log_interval: int = 1
    """Updates (PPO) or epochs (IL) between TensorBoard scalar writes."""
    adam_eps: float = 1e-5
    """Adam epsilon (both trainers)."""
    init_checkpoint: str = ""
    """Initialise the model weights from this checkpoint (e.g. IL before PPO fine-tuning): a path, or
    `pkg:agents/NAME.pt` for a shipped agent; '' = scratch."""
    device: str = "cpu"
    """`cpu`, `cuda` or `auto` (cuda when available); DD-PPO ranks use cuda:<local rank>."""
    torch_threads: int = 1
    """torch.set_num_threads per process; 0 leaves torch's default. One by default: the renderer
    already keeps the cores busy and more torch threads oversubscribe them (8-20x slower measured
    on a 2-core CPU machine); raise it on GPU-less many-core machines."""

    def validate(self) -> None:
        if self.algorithm not in ("il", "ppo"):
            raise ConfigError(f"train.algorithm={self.algorithm!r}: expected 'il' or 'ppo'")
        if self.num_envs < 1:
            raise ConfigError(f"train.num_envs={self.num_envs}: need at least 1")
        if self.device not in ("cpu", "cuda", "auto"):
            raise ConfigError(f"train.device={self.device!r}: expected cpu, cuda or auto")


@dataclass(frozen=True)
class PPOConfig:
    """DD-PPO; the defaults are the paper's hyperparameters (Krantz et al. 2021; docs/design.md, section 3.5)."""

    num_updates: int = 10000
    """PPO updates per run (each collects `rollout_steps` steps on every env of every rank)."""
    rollout_steps: int = 16
    """Steps per env per rollout (before straggler preemption)."""
    epochs: int = 2
    """Passes over each rollout."""
    num_mini_batches: int = 4
    """Mini-batches per epoch (split by env, so at most `train.num_envs`)."""
    lr: float = 2e-4
    """Adam learning rate."""
    clip: float = 0.2
    """PPO ratio clip and value clip epsilon."""
    clip_value_loss: bool = True
    """Clip the value loss around the rollout's values."""
    gamma: float = 0.99
    """Discount per waypoint step."""
    tau: float = 0.95
    """GAE lambda."""
    normalize_advantage: bool = True
    """Normalise advantages over the rollout (the paper; the released code does not)."""
    value_loss_coef: float = 0.5
    """c_v."""
    offset_reg_coef: float = 0.1146
    """c_r, weight of the offset regulariser (|mean offset| of the chosen frame, radians)."""
    entropy_coef: float = 0.1
    """c_e (the paper; the released code uses 0.01)."""
    pano_entropy_coef: float = 1.5
    """c_p."""
    offset_entropy_coef: float = 1.0
    """c_o."""
    distance_entropy_coef: float = 1.0
    """c_d."""
    max_grad_norm: float = 0.2
    """Global gradient-norm clip."""
    sync_fraction: float = 0.6
    """DD-PPO: a rank's rollout is preempted once this fraction of ranks has finished its own."""
    min_rollout_fraction: float = 0.25
    """DD-PPO: never preempt before this fraction of `rollout_steps` (habitat's rule)."""
    store_features: bool = True
    """With frozen encoders, store encoder features in the rollout instead of images."""
    critic_warmup_updates: int = 0
    """Updates at the start of a run (update count below this) that train the value head alone,
    on the value loss: the policy stays as initialised (`train.init_checkpoint`, e.g. an IL agent,
    whose value head imitation never trained) while the critic learns its returns, so that the
    first policy updates follow advantages of a fitted critic. 0: none (the paper, from scratch)."""

    def validate(self) -> None:
        if self.rollout_steps < 1 or self.epochs < 1 or self.num_mini_batches < 1:
            raise ConfigError("ppo.rollout_steps, ppo.epochs and ppo.num_mini_batches must be >= 1")
        if not 0.0 < self.sync_fraction <= 1.0:
            raise ConfigError(f"ppo.sync_fraction={self.sync_fraction}: expected a fraction in (0, 1]")


@dataclass(frozen=True)
class ILConfig:
    """Imitation learning from the waypoint expert."""

    mode: str = "dagger"
    """`teacher_forcing` (expert trajectories only) or `dagger` (expert/policy mixture, relabelled)."""
    iterations: int = 4
    """DAgger iterations (data collection rounds); teacher forcing collects once."""
    episodes_per_iteration: int = 0
    """Episodes collected per iteration; 0 = the whole split."""
    epochs_per_iteration: int = 4
    """Passes over all collected data after each collection round."""
    beta: float = 1.0
    """Probability of executing the expert's action in DAgger round 0."""
    beta_decay: float = 0.5
    """beta of round k = beta * beta_decay**k."""
    batch_episodes: int = 8
    """Episodes (whole sequences) per gradient step."""
    lr: float = 1e-3
    """Adam learning rate."""
    max_grad_norm: float = 1.0
    """Global gradient-norm clip."""
    max_steps: int = 200
    """Env steps (waypoints, or low-level actions for a low-level policy) per collected episode at most."""
    stop_weight: float = 1.0
    """Weight of the STOP class in the Pano cross-entropy (1 = unweighted; waypoint policies)."""
    inflection_weight: float = 1.0
    """Low-level policies (cma, seq2seq): weight of the inflection steps in the cross-entropy (an episode's
    first step and every step whose expert action differs from the previous step's; VLN-CE: 3.2;
    1 = unweighted; `train/il_lowlevel.py`)."""
    progress_weight: float = 0.0
    """Weight of the progress head's squared error in the loss (`train.il.progress_loss`; needs
    `model.progress_monitor`); 0 = not trained (a head without weight stays at its initialisation)."""
    data_dir: str = ""
    """Where collected episodes are written (one .pt shard per episode); '' = <out_dir>/il_data."""
    store_features: bool = True
    """With frozen encoders (`model.freeze_encoders`), shards keep the encoders' feature maps
    (float16) instead of the frames: each visited state is encoded once, at collection."""
    bptt_steps: int = 0
    """Truncated backpropagation through time: gradients flow through at most this many steps of
    a sequence (the update runs it in chunks, freeing each chunk's graph); 0 = whole sequences.
    The loss value does not depend on it."""

    def validate(self) -> None:
        if self.mode not in ("teacher_forcing", "dagger"):
            raise ConfigError(f"il.mode={self.mode!r}: expected 'teacher_forcing' or 'dagger'")
        if self.batch_episodes < 1 or self.iterations < 1 or self.epochs_per_iteration < 1:
            raise ConfigError("il.batch_episodes, il.iterations and il.epochs_per_iteration must be >= 1")
        if self.bptt_steps < 0:
            raise ConfigError(f"il.bptt_steps={self.bptt_steps}: expected >= 1 steps, or 0 for whole sequences")
        if not 0.0 <= self.beta <= 1.0:
            raise ConfigError(f"il.beta={self.beta}: expected a probability in [0, 1]")
        if self.inflection_weight <= 0.0:
            raise ConfigError(f"il.inflection_weight={self.inflection_weight}: expected a weight > 0 (1 = unweighted)")
        if self.progress_weight < 0.0:
            raise ConfigError(f"il.progress_weight={self.progress_weight}: expected a weight >= 0 (0 = no progress loss)")
        if not 0.0 <= self.beta_decay <= 1.0:
            raise ConfigError(f"il.beta_decay={self.beta_decay}: expected a factor in [0, 1] (beta of round k = beta * beta_decay**k)")


@dataclass(frozen=True)
class ExperimentConfig:
    """One training run: a shipped `configs/<name>.yaml` (or any YAML file) holds one of these (two levels deep)."""

    name: str = "experiment"
    """Run name (TensorBoard and report labels)."""
    data_dir: str = "data/tiny"
    """Benchmark directory with `{split}/{split}.json.gz` and `scenes/` (VLN-CE layout)."""
    out_dir: str = "runs/experiment"
    """Checkpoints (`latest.pt`, `best.pt`), TensorBoard events, `config.yaml`, IL data."""
    seed: int = 0
    """Root of the seed tree (`waypoint_vln.seeding`): envs, sampling, shuffling, init."""
    sim: SimConfig = field(default_factory=SimConfig)
    """Simulator settings; its frame sizes and sliding follow the env (`DERIVED_KEYS`)."""
    env: EnvConfig = field(default_factory=EnvConfig)
    """Training env (sliding off, as VLN-CE trains); its frame sizes follow the model's (`DERIVED_KEYS`)."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """The policy; `model.rgb_size` / `model.depth_size` are the run's one declaration of the frame sizes."""
    train: TrainConfig = field(default_factory=TrainConfig)
    il: ILConfig = field(default_factory=ILConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)

    DERIVED_KEYS: ClassVar[dict[str, str]] = {
        "env.rgb_size": "model.rgb_size",
        "env.depth_size": "model.depth_size",
        "sim.rgb_size": "model.rgb_size",
        "sim.depth_size": "model.depth_size",
        "sim.allow_sliding": "env.allow_sliding",
    }
    """Keys that `load_config` sets from their source: a file may leave them out or repeat the same
    value; a different value is refused."""
    SIGNED_KEYS: ClassVar[frozenset[str]] = frozenset({"env.slack_reward"})
    """Number keys that may be negative (`load_config` refuses any other negative number)."""

    def validate(self) -> None:
        if self.seed < 0:
            raise ConfigError(f"seed={self.seed}: must be >= 0")
        for part in (self.train, self.il, self.ppo):
            part.validate()
        try:
            self.env.validate()
            self.model.validate()
        except ValueError as e:
            raise ConfigError(str(e)) from e
        frozen_problem = self.model.frozen_weights_problem()
        if frozen_problem and not self.train.init_checkpoint:   # an init checkpoint brings the encoder weights
            raise ConfigError(frozen_problem)
        for key in ("rgb_size", "depth_size"):
            if getattr(self.env, key) != getattr(self.model, key):
                raise ConfigError(
                    f"env.{key}={getattr(self.env, key)} but model.{key}={getattr(self.model, key)}: the env must "
                    f"render the frames at the size the model expects; set both to the same value"
                )
        if self.env.render_frames == "forward" and self.model.action_space != "lowlevel":
            raise ConfigError(f"env.render_frames=forward with model.architecture={self.model.architecture!r}: a waypoint "
                              f"policy reads all 12 frames; set env.render_frames=all")
        if self.il.progress_weight > 0 and not self.model.progress_monitor:
            raise ConfigError(f"il.progress_weight={self.il.progress_weight} needs a progress head: set "
                              f"model.progress_monitor=true (or il.progress_weight=0)")
        if self.train.algorithm == "ppo" and self.model.action_space != "waypoint":
            raise ConfigError(f"train.algorithm=ppo with model.architecture={self.model.architecture!r}: the PPO trainer "
                              f"runs waypoint policies only; train this model with train.algorithm=il")
        if self.train.algorithm == "ppo" and self.ppo.num_mini_batches > self.train.num_envs:
            raise ConfigError(
                f"ppo.num_mini_batches={self.ppo.num_mini_batches} > train.num_envs={self.train.num_envs}: "
                f"recurrent mini-batches split the envs; lower one or raise the other"
            )


SHIPPED_CONFIGS_DIR = Path(__file__).resolve().parents[1] / "configs"
"""The experiment configs installed with the package (`waypoint_vln/configs/*.yaml`)."""


def shipped_configs(shipped_dir: Path = SHIPPED_CONFIGS_DIR) -> list[str]:
    """Names of the shipped configs in `shipped_dir` (default: the experiment configs, `train
    --config NAME`), sorted."""
    return sorted(p.stem for p in shipped_dir.glob("*.yaml"))


def config_path(name_or_path: str | Path, shipped_dir: Path = SHIPPED_CONFIGS_DIR) -> Path:
    """The YAML file of `name_or_path`: that file when it exists, else the config of that name
    (`wpn-dc` or `wpn-dc.yaml`) shipped in `shipped_dir`; ConfigError listing the shipped names otherwise."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.parent == Path(".") and path.suffix in ("", ".yaml"):
        shipped = shipped_dir / f"{path.name.removesuffix('.yaml')}.yaml"
        if shipped.is_file():
            return shipped
    raise ConfigError(f"{name_or_path}: no such config file and no shipped config of that name; "
                      f"shipped: {', '.join(shipped_configs(shipped_dir))}")


def load_experiment(name_or_path: str | Path, overrides: list[str] | None = None) -> ExperimentConfig:
    """The validated experiment of a config file or shipped name (`config_path`) plus `key=value` overrides."""
    return load_config(ExperimentConfig, config_path(name_or_path), overrides)
