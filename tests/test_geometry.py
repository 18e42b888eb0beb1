"""The shared angle convention and panorama layout (`waypoint_vln.geometry`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from waypoint_vln.geometry import FRAME_SPACING_DEG, FRAME_SPACING_RAD, NUM_FRAMES, wrap_angle


def test_the_panorama_is_twelve_frames_of_thirty_degrees():
    assert NUM_FRAMES == 12
    assert FRAME_SPACING_DEG == 30.0
    assert FRAME_SPACING_RAD == pytest.approx(math.radians(30.0), abs=1e-15)
    assert NUM_FRAMES * FRAME_SPACING_RAD == pytest.approx(2 * math.pi, abs=1e-12)


@pytest.mark.parametrize("angle, expected", [(-math.pi, math.pi), (math.pi, math.pi), (3 * math.pi, math.pi),
                                             (-3 * math.pi, math.pi), (0.0, 0.0), (2 * math.pi + 0.5, 0.5),
                                             (-2 * math.pi - 0.5, -0.5), (7, 7 - 2 * math.pi)])
def test_wrap_angle_maps_into_minus_pi_exclusive_to_pi_inclusive(angle, expected):
    assert wrap_angle(angle) == pytest.approx(expected, abs=1e-12)
    assert isinstance(wrap_angle(angle), float)


def test_floats_arrays_and_tensors_share_one_convention():
    angles = np.concatenate([np.linspace(-10, 10, 401), [-math.pi, math.pi, 3 * math.pi, -5 * math.pi]])
    scalars = np.array([wrap_angle(float(a)) for a in angles])
    array = wrap_angle(angles)
    tensor = wrap_angle(torch.tensor(angles, dtype=torch.float64))
    assert isinstance(array, np.ndarray) and isinstance(tensor, torch.Tensor)
    for values in (scalars, array, tensor.numpy()):
        assert ((values > -math.pi) & (values <= math.pi)).all()
        np.testing.assert_allclose(np.cos(values), np.cos(angles), atol=1e-9)
        np.testing.assert_allclose(np.sin(values), np.sin(angles), atol=1e-9)
    np.testing.assert_allclose(array, scalars, atol=1e-12)
    np.testing.assert_allclose(tensor.numpy(), scalars, atol=1e-12)
    assert wrap_angle(torch.tensor([-math.pi], dtype=torch.float32)).item() == pytest.approx(math.pi)
