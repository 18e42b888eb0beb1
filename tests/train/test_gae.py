"""GAE against a hand computation: STOP terminates (no bootstrap), the step limit truncates (bootstrapped)."""

import torch

from waypoint_vln.train.rollout import compute_gae

G, L = 0.9, 0.8


def test_gae_matches_hand_computation_with_termination_and_truncation():
    # one env, 4 steps: step 1 terminates (STOP), step 3 is truncated with V(final) = 5.
    r = torch.tensor([[1.0], [2.0], [0.5], [-1.0]])
    v = torch.tensor([[0.3], [0.6], [0.2], [0.4], [9.0]])  # v[4] belongs to the next episode
    term = torch.tensor([[0.0], [1.0], [0.0], [0.0]])
    trunc = torch.tensor([[0.0], [0.0], [0.0], [1.0]])
    tv = torch.tensor([[0.0], [0.0], [0.0], [5.0]])
    adv, ret = compute_gae(r, v, term, trunc, tv, G, L)

    d3 = -1.0 + G * 5.0 - 0.4  # truncated: bootstrap with V(final), never with v[4]
    a3 = d3
    d2 = 0.5 + G * 0.4 - 0.2
    a2 = d2 + G * L * a3
    d1 = 2.0 - 0.6  # terminated: no future value
    a1 = d1
    d0 = 1.0 + G * 0.6 - 0.3
    a0 = d0 + G * L * a1
    expected = torch.tensor([[a0], [a1], [a2], [a3]])
    torch.testing.assert_close(adv, expected)
    torch.testing.assert_close(ret, expected + v[:4])


def test_gae_bootstraps_unfinished_tail_and_columns_are_independent():
    r = torch.tensor([[1.0, 0.0], [1.0, 0.0]])
    v = torch.tensor([[0.0, 1.0], [0.0, 1.0], [2.0, 3.0]])
    zeros = torch.zeros(2, 2)
    adv, _ = compute_gae(r, v, zeros, zeros, zeros, G, L)
    # env 0: a1 = 1 + 0.9*2, a0 = 1 + 0 + 0.72*a1 ; env 1: a1 = 0.9*3 - 1, a0 = 0.9*1 - 1 + 0.72*a1
    a1 = 1 + G * 2.0
    b1 = G * 3.0 - 1.0
    torch.testing.assert_close(adv, torch.tensor([[1 + G * L * a1, G - 1 + G * L * b1], [a1, b1]]))
