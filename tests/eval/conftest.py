"""A one-scene benchmark built in code (`builtin.benchmark`'s generator), shared by the eval tests."""

import pytest

from waypoint_vln.builtin.benchmark import Profile, generate_benchmark


@pytest.fixture(scope="session")
def mini_data(tmp_path_factory):
    """data_dir with a val_unseen split of 6 episodes (2 paths x 3 instructions) in one house."""
    out = tmp_path_factory.mktemp("eval_mini")
    generate_benchmark(out, Profile("eval-mini", 0, 1, 0, 0, 0, 2, 0), seed=0, workers=1)
    return out
