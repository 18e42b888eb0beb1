"""Decision quality (train/decisions.py): the scores of hand-made choices against hand-made
expert labels, and the whole check on the tiny benchmark."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
import torch

from waypoint_vln.config import to_dict
from waypoint_vln.data.episodes import load_split
from waypoint_vln.models.distributions import STOP_INDEX, WaypointActionBatch
from waypoint_vln.train.builders import build_policy
from waypoint_vln.train.decisions import _score, decision_quality
from waypoint_vln.train.il import SequenceBatch

from .conftest import small_config

# Two expert episodes, time-major [T = 3, B = 2]: episode 0 moves to frames 0 and 3, then stops;
# episode 1 moves to frame 11 (offset +10 deg), then stops; its third step is padding.
PANO = torch.tensor([[0, 11], [3, STOP_INDEX], [STOP_INDEX, STOP_INDEX]])
OFFSET_DEG = torch.tensor([[0.0, 10.0], [-5.0, 0.0], [0.0, 0.0]])
VALID = torch.tensor([[True, True], [True, True], [True, False]])


def actions(pano: torch.Tensor, offset_deg: torch.Tensor) -> WaypointActionBatch:
    return WaypointActionBatch.from_pano_index(pano.reshape(-1), torch.deg2rad(offset_deg.reshape(-1)), torch.ones(pano.numel()))


class FixedPolicy:
    """A policy stand-in whose most probable action at each step is given; records the instruction it read."""

    def __init__(self, pano: torch.Tensor, offset_deg: torch.Tensor):
        self.action, self.training, self.instructions = actions(pano, offset_deg), True, []

    def eval(self):
        self.training = False

    def train(self, mode: bool = True):
        self.training = mode

    def initial_state(self, batch: int, device):
        return torch.zeros(batch, 1)

    def forward_sequence(self, obs, state, masks):
        self.instructions.append(obs["instruction"].clone())
        logits = torch.nn.functional.one_hot(torch.where(self.action.stop, STOP_INDEX, self.action.frame), STOP_INDEX + 1).float()
        action = self.action
        return SimpleNamespace(distribution=SimpleNamespace(pano_logits=logits, mode=lambda: action))


def batch() -> SequenceBatch:
    obs = {"instruction": torch.ones(3, 2, 5, dtype=torch.int64)}
    return SequenceBatch(obs, torch.ones(3, 2), VALID, actions(PANO, OFFSET_DEG))


def test_the_expert_s_own_choices_score_perfectly():
    q = _score(FixedPolicy(PANO, OFFSET_DEG), batch(), "given")
    assert (q.episodes, q.steps, q.moving_steps) == (2, 5, 3)
    assert q.frame_accuracy == q.heading_within_30 == q.first_heading_within_30 == q.stop_recall == q.stop_precision == 1.0
    assert q.median_heading_error_deg == pytest.approx(0.0, abs=1e-5)


def test_a_neighbouring_frame_with_a_compensating_offset_is_the_expert_s_heading():
    # step 0 of episode 1: frame 0 with offset -15 deg is 345 deg, the expert's 11 * 30 + 10 = 340 deg: 5 deg off
    pano = torch.tensor([[1, 0], [3, STOP_INDEX], [STOP_INDEX, STOP_INDEX]])          # episode 0, step 0: 29 deg off
    offset = torch.tensor([[-1.0, -15.0], [10.0, 0.0], [0.0, 0.0]])                     # episode 0, step 1: 15 deg off
    q = _score(FixedPolicy(pano, offset), batch(), "given")
    assert q.frame_accuracy == pytest.approx(3 / 5)             # two first steps in another frame
    assert q.heading_within_30 == 1.0 and q.first_heading_within_30 == 1.0
    assert q.median_heading_error_deg == pytest.approx(15.0, abs=1e-4)


def test_stopping_everywhere_has_full_recall_and_the_share_of_stops_as_precision():
    always = torch.full((3, 2), STOP_INDEX)
    q = _score(FixedPolicy(always, torch.zeros(3, 2)), batch(), "given")
    assert q.stop_recall == 1.0 and q.stop_precision == pytest.approx(2 / 5)
    assert q.moving_steps == 0 and math.isnan(q.heading_within_30) and math.isnan(q.median_heading_error_deg)


def test_moving_at_the_goal_misses_the_stop_and_a_wrong_turn_counts_against_the_heading():
    pano = torch.tensor([[6, 11], [3, 2], [STOP_INDEX, STOP_INDEX]])                   # episode 0 turns back; episode 1 walks on
    q = _score(FixedPolicy(pano, OFFSET_DEG), batch(), "given")
    assert q.stop_recall == pytest.approx(1 / 2) and q.stop_precision == 1.0
    assert q.heading_within_30 == pytest.approx(2 / 3) and q.first_heading_within_30 == pytest.approx(1 / 2)


def test_padding_blanks_the_instruction_the_policy_reads():
    policy = FixedPolicy(PANO, OFFSET_DEG)
    _score(policy, batch(), "padding")
    _score(policy, batch(), "given")
    assert int(policy.instructions[0].abs().sum()) == 0 and bool((policy.instructions[1] == 1).all())
    assert policy.training                                       # left in the mode it was in


def test_the_check_on_the_tiny_benchmark_is_deterministic(tiny_data, tmp_path):
    cfg = small_config(tiny_data, tmp_path)
    split = load_split(tiny_data, "val_unseen", check=False)
    torch.manual_seed(0)
    policy = build_policy(cfg.model, split)
    ids = [e.episode_id for e in split.episodes[:2]]
    first = decision_quality(to_dict(cfg), policy, tiny_data, "val_unseen", ids)
    assert set(first) == {"given", "padding"}
    q = first["given"]
    assert q.episodes == 2 and q.steps >= 2 and 0.0 <= q.stop_recall <= 1.0 and 0.0 <= q.frame_accuracy <= 1.0
    assert decision_quality(to_dict(cfg), policy, tiny_data, "val_unseen", ids) == first
    assert not list(tmp_path.iterdir())                            # nothing written to the run's out_dir
    with pytest.raises(ValueError, match="instruction 'other-path'"):
        decision_quality(to_dict(cfg), policy, tiny_data, "val_unseen", ids, ("other-path",))
