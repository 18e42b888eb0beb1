import torch
from torch import nn

from waypoint_vln.models.recurrent import masked_gru


def test_masked_gru_equals_the_step_loop_and_resets_at_mask_zero():
    torch.manual_seed(0)
    cell = nn.GRUCell(5, 4)
    t_len, n = 6, 3
    inputs, start = torch.randn(t_len, n, 5), torch.randn(n, 4)
    masks = torch.ones(t_len, n)
    masks[2, 1] = masks[4, 0] = 0.0
    outputs, last = masked_gru(cell, inputs, start, masks)
    assert outputs.shape == (t_len * n, 4) and last.shape == (n, 4)
    state, expected = start, []
    for t in range(t_len):
        state = cell(inputs[t], state * masks[t].unsqueeze(-1))
        expected.append(state)
    torch.testing.assert_close(outputs, torch.cat(expected), rtol=0, atol=0)
    torch.testing.assert_close(last, state, rtol=0, atol=0)
    # after a reset the state before it does not matter: env 1 from step 2 on
    other, _ = masked_gru(cell, inputs, torch.randn(n, 4) * 5, masks)
    rows = outputs.view(t_len, n, 4)
    torch.testing.assert_close(other.view(t_len, n, 4)[2:, 1], rows[2:, 1], rtol=0, atol=0)
    assert not torch.allclose(other.view(t_len, n, 4)[:2, 1], rows[:2, 1])
