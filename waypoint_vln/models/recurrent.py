"""The masked GRU pass every policy's recurrent part is made of.

A policy's recurrent cells see inputs that do not depend on the cell's own earlier outputs (the
WPN's visual-history GRU reads the frames and the previous action; its action GRU reads what the
attentions make of the visual history), so each cell runs alone over all T steps, one small
`GRUCell` call per step, and everything between two cells is computed for the T * N rows at
once. The masks reset the state at episode starts inside the sequence.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn


def masked_gru(cell: nn.GRUCell, inputs: Tensor, state: Tensor, masks: Tensor) -> tuple[Tensor, Tensor]:
    """Run `cell` over T steps: inputs [T, N, I], state [N, H] before step 0, masks [T, N]
    (1 = the step continues the previous step's episode, 0 = an episode start: the state is
    zeroed before the step). Returns (the state after each step [T * N, H], time-major; the
    state after the last step [N, H]). Identical to T calls of `cell(inputs[t], state * masks[t])`."""
    outputs = []
    for m, x in zip(masks.unsqueeze(-1).unbind(0), inputs.unbind(0), strict=True):
        state = cell(x, state * m)
        outputs.append(state)
    return torch.cat(outputs), state
