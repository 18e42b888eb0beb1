"""Fixtures every test directory may use: the reference data outside the repository, and a
habitat-style scene file built in code.

Reference data (marker `real_data`). A few tests compare the code with published files that the
repository does not ship: VLN-CE's R2R episode files and two of habitat-sim's test scenes. They
live in one folder, `<repo root>/../shared/data` unless the environment variable
`WAYPOINT_VLN_SHARED_DATA` names another one, laid out as `REFERENCE_DATA` lists. A test gets
them only through the fixtures `r2r_ce_dir` and `external_scenes_dir`; a test that requests one
(directly or through another fixture) is marked `real_data` automatically, and skips with a
reason that says which files are missing and where to put them. Select or deselect these tests
with `-m real_data` / `-m "not real_data"`. A test that picks such a fixture at run time
(`request.getfixturevalue`) carries the marker itself.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import pytest
import trimesh
from meshes import WALL_HEIGHT, slab, walled_room

SHARED_DATA_ENV = "WAYPOINT_VLN_SHARED_DATA"
REAL_DATA_MARKER = "real_data"


@dataclass(frozen=True)
class ReferenceData:
    """One folder of reference data under the shared data folder, and where to get it."""

    folder: str
    files: tuple[str, ...]  # relative to `folder`; the tests read these
    source: str  # what it is and where it is published

    def locate(self) -> Path:
        """The folder, or skip the requesting test naming what is missing and how to provide it."""
        root = shared_data_dir()
        missing = [f for f in self.files if not (root / self.folder / f).is_file()]
        if missing:
            pytest.skip(f"{REAL_DATA_MARKER}: needs {self.source} in {root / self.folder}/ "
                        f"(missing {missing[0]}{f' and {len(missing) - 1} more' if len(missing) > 1 else ''}); "
                        f"put the files there or set {SHARED_DATA_ENV} to the folder that holds "
                        f"{self.folder}/")
        return root / self.folder


REFERENCE_DATA = {
    "r2r_ce_dir": ReferenceData(
        folder="R2R_VLNCE_v1-3_preprocessed",
        files=("train/train.json.gz", "val_seen/val_seen.json.gz", "val_seen/val_seen_gt.json.gz",
               "val_unseen/val_unseen.json.gz", "test/test.json.gz", "embeddings.json.gz"),
        source="VLN-CE's R2R episode files (R2R_VLNCE_v1-3_preprocessed.zip, linked from the "
               "README of github.com/jacobkrantz/VLN-CE, unzipped)"),
    "external_scenes_dir": ReferenceData(
        folder="external_scenes",
        files=("simple_room.glb", "simple_room.stage_config.json",
               "stage_floor1.glb", "stage_floor1.stage_config.json"),
        source="habitat-sim's test scenes simple_room and stage_floor1 with their "
               ".stage_config.json (data/test_assets/scenes/ in github.com/facebookresearch/habitat-sim)"),
}


def shared_data_dir() -> Path:
    """The folder holding the reference data: $WAYPOINT_VLN_SHARED_DATA, else ../shared/data
    beside the repository root."""
    override = os.environ.get(SHARED_DATA_ENV)
    if override:
        return Path(override).expanduser().resolve()
    return Path(__file__).resolve().parents[1].parent / "shared" / "data"


def pytest_collection_modifyitems(config, items):
    """Mark every test that requests a reference-data fixture (transitively) as `real_data`."""
    for item in items:
        if REFERENCE_DATA.keys() & set(getattr(item, "fixturenames", ())):
            item.add_marker(REAL_DATA_MARKER)


@pytest.fixture(scope="session")
def r2r_ce_dir() -> Path:
    """VLN-CE's `R2R_VLNCE_v1-3_preprocessed` folder (the four splits, val_seen ground truth,
    GloVe embeddings); skips the test when absent."""
    return REFERENCE_DATA["r2r_ce_dir"].locate()


@pytest.fixture(scope="session")
def external_scenes_dir() -> Path:
    """habitat-sim's `simple_room.glb` and `stage_floor1.glb` with their stage configs; skips the
    test when absent."""
    return REFERENCE_DATA["external_scenes_dir"].locate()



@pytest.fixture(scope="session")
def tiny_benchmark(tmp_path_factory) -> Path:
    """The tiny built-in benchmark, generated once per session (2 workers, seed 0)."""
    from waypoint_vln.builtin.benchmark import generate_benchmark

    out = tmp_path_factory.mktemp("tiny_benchmark")
    generate_benchmark(out, "tiny", seed=0, workers=2)
    return out


# -- a habitat-style scene file built in code --------------------------------------------------

STAGE_ROOM_SIZE = (8.0, 6.0)  # metres along world x and z
STAGE_PILLAR = ((1.0, 2.0), (-1.0, 0.5))  # world x range, z range (metres), floor to 2.5 m


@pytest.fixture(scope="session")
def stage_scene_file(tmp_path_factory) -> Path:
    """`stage_room.glb` with a habitat `stage_room.stage_config.json` beside it, like the external
    test scenes: z up, +y front, no sidecar. In the world frame (y up) it is an open room of
    STAGE_ROOM_SIZE centred at the origin, floor at y = 0, 2.5 m walls, with a pillar at
    STAGE_PILLAR."""
    x, z = STAGE_ROOM_SIZE[0] / 2, STAGE_ROOM_SIZE[1] / 2
    (px0, px1), (pz0, pz1) = STAGE_PILLAR
    world = trimesh.util.concatenate(walled_room(-x, x, -z, z, ceiling=False)
                                     + [slab(px0, px1, pz0, pz1, 0.0, WALL_HEIGHT)])
    source = world.copy()  # world (x, y, z) is source (x, -z, y): a rotation, windings kept
    source.vertices = world.vertices[:, [0, 2, 1]] * [1, -1, 1]
    folder = tmp_path_factory.mktemp("stage_scene")
    path = folder / "stage_room.glb"
    path.write_bytes(trimesh.Scene(source).export(file_type="glb"))
    (folder / "stage_room.stage_config.json").write_text(
        json.dumps({"render_asset": path.name, "up": [0, 0, 1], "front": [0, 1, 0]}))
    return path
