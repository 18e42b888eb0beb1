"""Known values of the VLN-CE metrics on hand-built trajectories (metres)."""

import math

import numpy as np
import pytest

from waypoint_vln.eval.metrics import (
    drop_consecutive_duplicates,
    dtw_distance,
    episode_metrics,
    fastdtw_distance,
    ndtw,
    path_length,
)


def xz(points):
    """float[N, 3] from (x, z) pairs on the floor y = 0."""
    return np.array([[x, 0.0, z] for x, z in points], dtype=float)


def naive_dtw(query, reference):
    table = np.full((len(query) + 1, len(reference) + 1), np.inf)
    table[0, 0] = 0.0
    for i in range(1, len(query) + 1):
        for j in range(1, len(reference) + 1):
            cost = np.linalg.norm(query[i - 1] - reference[j - 1])
            table[i, j] = cost + min(table[i - 1, j], table[i, j - 1], table[i - 1, j - 1])
    return table[-1, -1]


def l_path_geodesic(points):
    """Geodesic distance to the goal (4, 3) along an L corridor (0,0)->(4,0)->(4,3)."""
    out = []
    for x, _, z in points:
        out.append(3.0 - z if x >= 4.0 - 1e-9 else (4.0 - x) + 3.0)
    return np.array(out)


def test_straight_corridor_success():
    positions = xz([(0.25 * i, 0.0) for i in range(41)])
    m = episode_metrics(positions, 10.0 - positions[:, 0], stopped=True, start_distance=10.0, reference=positions)
    assert m["path_length"] == pytest.approx(10.0)
    assert m["distance_to_goal"] == pytest.approx(0.0)
    assert m["success"] == 1.0 and m["oracle_success"] == 1.0
    assert m["spl"] == pytest.approx(1.0)
    assert m["ndtw"] == pytest.approx(1.0) and m["sdtw"] == pytest.approx(1.0)


def test_l_shaped_path_with_detour():
    reference = xz([(0, 0), (4, 0), (4, 3)])
    # overshoot 1 m past the corner and come back: TL = 4 + 1 + 1 + 3 = 9, d0 = 7
    positions = xz([(0, 0), (4, 0), (5, 0), (4, 0), (4, 3)])
    geodesic = l_path_geodesic(positions)
    geodesic[2] = 3.0 + 1.0  # 1 m past the corner along the dead end
    m = episode_metrics(positions, geodesic, stopped=True, start_distance=7.0, reference=reference)
    assert m["path_length"] == pytest.approx(9.0)
    assert m["success"] == 1.0
    assert m["spl"] == pytest.approx(7.0 / 9.0)
    # DTW by hand: (0,0)-r0 0, (4,0)-r1 0, (5,0)-r1 1, (4,0)-r1 0, (4,3)-r2 0 => 1
    assert m["ndtw"] == pytest.approx(math.exp(-1.0 / (3 * 3.0)))


def test_failed_stop_is_not_success_but_oracle_success():
    positions = xz([(0, 0), (4, 0), (4, 2.5)])
    m = episode_metrics(positions, l_path_geodesic(positions), stopped=False, start_distance=7.0,
                        reference=xz([(0, 0), (4, 0), (4, 3)]))
    assert m["distance_to_goal"] == pytest.approx(0.5)
    assert m["success"] == 0.0 and m["spl"] == 0.0 and m["sdtw"] == 0.0
    assert m["oracle_success"] == 1.0 and m["oracle_distance_to_goal"] == pytest.approx(0.5)


def test_stop_at_exactly_three_metres_fails():
    positions = xz([(0, 0), (2, 0)])
    m = episode_metrics(positions, [5.0, 3.0], stopped=True, start_distance=5.0, reference=xz([(0, 0), (5, 0)]))
    assert m["distance_to_goal"] == 3.0
    assert m["success"] == 0.0 and m["oracle_success"] == 0.0
    just_inside = episode_metrics(positions, [5.0, 2.999], stopped=True, start_distance=5.0, reference=xz([(0, 0), (5, 0)]))
    assert just_inside["success"] == 1.0 and just_inside["spl"] == pytest.approx(1.0)


def test_oracle_success_from_an_intermediate_step():
    positions = xz([(0, 0), (4, 0), (4, 2), (0, 0)])
    m = episode_metrics(positions, [7.0, 3.0, 1.0, 7.0], stopped=True, start_distance=7.0,
                        reference=xz([(0, 0), (4, 0), (4, 3)]))
    assert m["success"] == 0.0 and m["oracle_success"] == 1.0
    assert m["oracle_distance_to_goal"] == pytest.approx(1.0)


def test_inequalities_on_random_trajectories():
    rng = np.random.default_rng(0)
    for _ in range(50):
        n = int(rng.integers(1, 30))
        positions = np.cumsum(rng.normal(size=(n, 3)) * [1, 0, 1], axis=0)
        distances = rng.uniform(0, 8, size=n)
        m = episode_metrics(positions, distances, stopped=bool(rng.integers(2)), start_distance=float(rng.uniform(0, 10)),
                            reference=rng.normal(size=(int(rng.integers(1, 20)), 3)))
        assert m["spl"] <= m["success"] + 1e-12
        assert m["oracle_success"] >= m["success"]
        assert m["sdtw"] <= m["ndtw"] + 1e-12
        assert 0.0 <= m["ndtw"] <= 1.0
        assert m["oracle_distance_to_goal"] <= m["distance_to_goal"]


def test_ndtw_by_hand_and_duplicates_dropped():
    reference = xz([(0, 0), (1, 0)])
    positions = xz([(0, 0), (0, 1)])
    expected = math.exp(-math.sqrt(2.0) / (2 * 3.0))
    assert ndtw(positions, reference) == pytest.approx(expected)
    stuttering = xz([(0, 0), (0, 0), (0, 1), (0, 1), (0, 1)])
    assert len(drop_consecutive_duplicates(stuttering)) == 2
    assert ndtw(stuttering, reference) == pytest.approx(expected)
    # a revisit (not consecutive) is kept
    assert len(drop_consecutive_duplicates(xz([(0, 0), (1, 0), (0, 0)]))) == 3


def test_exact_dtw_matches_textbook_recurrence():
    rng = np.random.default_rng(1)
    for n, m in [(1, 1), (1, 7), (9, 1), (13, 21), (40, 6)]:
        q, r = rng.normal(size=(n, 3)), rng.normal(size=(m, 3))
        assert dtw_distance(q, r) == pytest.approx(naive_dtw(q, r), rel=1e-12)


def test_fastdtw_is_an_upper_bound_and_exact_on_short_inputs():
    rng = np.random.default_rng(2)
    for n, m in [(2, 2), (2, 9), (17, 5), (64, 33), (100, 100)]:
        q, r = np.cumsum(rng.normal(size=(n, 3)), axis=0), np.cumsum(rng.normal(size=(m, 3)), axis=0)
        exact, approx = dtw_distance(q, r), fastdtw_distance(q, r)
        assert approx >= exact - 1e-9
        if min(n, m) < 3:  # below radius + 2 fastdtw falls back to full DTW
            assert approx == pytest.approx(exact)
    line = xz([(0.1 * i, 0) for i in range(50)])
    assert fastdtw_distance(line, line) == 0.0
    assert ndtw(line, line, method="fastdtw") == 1.0


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="distances_to_goal"):
        episode_metrics(xz([(0, 0), (1, 0)]), [1.0], True, 1.0, xz([(0, 0)]))
    with pytest.raises(ValueError, match="positions"):
        path_length(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="method"):
        ndtw(xz([(0, 0)]), xz([(0, 0)]), method="approximate")


def _lattice(n: int, a: int, b: int) -> np.ndarray:
    """A path on integer cells (many equal costs, so DTW ties decide the warping path)."""
    i = np.arange(n)
    return np.stack([(a * i) % 3, np.zeros(n), (b * i * i) % 5 + i // 4], axis=1).astype(float)


def _spiral(n: int, turns: float, scale: float) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)
    return np.stack([scale * t * np.cos(2 * np.pi * turns * t), np.zeros(n), scale * t * np.sin(2 * np.pi * turns * t)], axis=1)


def test_fastdtw_agrees_with_the_former_hand_written_copy():
    """The `fastdtw` package gives the distances of the FastDTW copy the project shipped before
    it depended on the package (values recorded from that copy; 300 random and lattice cases
    agreed to 0.0 when it was replaced)."""
    cases = [(_lattice(n, a, b), _lattice(m, b, a)) for n, m, a, b in [(5, 7, 1, 2), (17, 9, 2, 1), (40, 33, 1, 3), (64, 21, 2, 2)]]
    cases += [(_spiral(n, t, s), _spiral(m, t + 0.25, s * 1.1)) for n, m, t, s in [(3, 8, 1, 2.0), (25, 40, 1.5, 5.0), (90, 30, 2.0, 8.0), (57, 57, 0.5, 3.0)]]
    recorded = [8.656854249492381, 23.04590467207512, 70.6002674670295, 237.2381412393438,
                7.681290035571253, 35.050532681348926, 70.29925245237621, 62.99355317313692]
    assert [fastdtw_distance(q, r) for q, r in cases] == pytest.approx(recorded, rel=1e-12)
    assert fastdtw_distance(*cases[2]) > dtw_distance(*cases[2]) + 5.0  # an approximation, not the exact DTW
