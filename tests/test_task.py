"""The success radius and SPL have one home (`waypoint_vln.task`) that env, data and eval read."""

from __future__ import annotations

import math

import pytest

from waypoint_vln.data.episodes import Goal
from waypoint_vln.env.base import EnvConfig
from waypoint_vln.eval.evaluator import EvalConfig
from waypoint_vln.eval.sct import RRTStarConfig
from waypoint_vln.task import (
    FORWARD_STEP_M,
    NUM_TURN_HEADINGS,
    SUCCESS_DISTANCE,
    TURN_STEP_RAD,
    spl,
)


def test_every_layer_defaults_to_the_one_success_radius():
    assert SUCCESS_DISTANCE == 3.0
    assert EnvConfig().success_distance == EvalConfig().success_distance == SUCCESS_DISTANCE
    assert RRTStarConfig().success_distance == Goal([0.0, 0.0, 0.0]).radius == SUCCESS_DISTANCE


@pytest.mark.parametrize("success, d0, tl, expected", [
    (1.0, 6.0, 6.0, 1.0), (1.0, 7.0, 9.0, 7.0 / 9.0), (1.0, 5.0, 4.0, 1.0), (0.0, 5.0, 5.0, 0.0),
    (1.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 0.0), (True, 3.0, 6.0, 0.5),
])
def test_spl_is_success_weighted_by_path_length(success, d0, tl, expected):
    assert spl(success, d0, tl) == pytest.approx(expected)


def test_the_evaluator_refuses_a_non_positive_radius():
    with pytest.raises(ValueError, match="success_distance"):
        EvalConfig(success_distance=0.0).validate()


def test_vln_ce_low_level_step_sizes():
    assert (FORWARD_STEP_M, TURN_STEP_RAD, NUM_TURN_HEADINGS) == (0.25, math.radians(15.0), 24)
