"""Scene files: save/load round trips, glTF flattening, habitat stage frames, errors, room lookup."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
import trimesh

from waypoint_vln.builtin.layout import generate_house
from waypoint_vln.sim.maps import draw_pose, draw_scene_map
from waypoint_vln.sim.navmesh import WalkableGrid
from waypoint_vln.sim.render import PanoramaRenderer
from waypoint_vln.sim.scene import Door, Room, Scene, SceneError, SceneObject


def _box_triangles(lo, hi) -> np.ndarray:
    box = trimesh.creation.box(extents=np.subtract(hi, lo))
    return np.asarray(box.triangles) + (np.add(lo, hi) / 2)


def _mesh(triangles: np.ndarray) -> trimesh.Trimesh:
    return trimesh.Trimesh(vertices=triangles.reshape(-1, 3),
                           faces=np.arange(len(triangles) * 3).reshape(-1, 3), process=False)


def _annotated_scene() -> Scene:
    tris = np.concatenate([_box_triangles([-2, -0.1, -2], [2, 0, 2]),
                           _box_triangles([0.5, 0, 0.5], [1, 0.8, 1])])
    colors = np.zeros((len(tris), 3), np.uint8)
    colors[:12] = (200, 100, 50)
    colors[12:] = (10, 220, 30)
    return Scene(
        name="unit", mesh=_mesh(tris), face_colors=colors,
        rooms=[Room(0, "kitchen", [[-2, -2], [0, -2], [0, 2], [-2, 2]]),
               Room(1, "living room", [[0, -2], [2, -2], [2, 2], [0, 2]], floor_y=0.0, level=0)],
        objects=[SceneObject(0, "table", "green", 1, [0.5, 0, 0.5], [1, 0.8, 1])],
        doors=[Door(0, (0, 1), [0.0, 0.0, 1.0], 0.9, [1.0, 0.0])],
        ceiling_height=2.5)


def _textured_scene() -> Scene:
    """A vertex-coloured floor plus a textured quad; faces in the order `load` produces."""
    floor = _box_triangles([-2, -0.1, -2], [2, 0, 2])
    quad = np.array([[[-1, 0, -1], [1, 0, -1], [1, 2, -1]], [[-1, 0, -1], [1, 2, -1], [-1, 2, -1]]], float)
    uv = np.array([[[0, 0], [1, 0], [1, 1]], [[0, 0], [1, 1], [0, 1]]], np.float32)
    texture = np.array([[[255, 0, 0], [0, 0, 255]], [[0, 255, 0], [255, 255, 0]]], np.uint8)
    n_floor = len(floor)
    return Scene(name="textured", mesh=_mesh(np.concatenate([floor, quad])),
                 face_colors=np.vstack([np.tile([90, 90, 90], (n_floor, 1)), np.tile([128, 128, 64], (2, 1))]),
                 textures=[texture],
                 face_uv=np.concatenate([np.zeros((n_floor, 3, 2), np.float32), uv]),
                 face_texture=np.array([-1] * n_floor + [0, 0]))


def test_save_load_round_trip(tmp_path):
    scene = _annotated_scene()
    path = scene.save(tmp_path / "unit.glb")
    assert path.exists() and (tmp_path / "unit.json").exists()
    loaded = Scene.load(path)
    assert loaded.name == "unit"
    np.testing.assert_allclose(loaded.mesh.triangles, scene.mesh.triangles, atol=1e-6)
    np.testing.assert_array_equal(loaded.face_colors, scene.face_colors)
    assert [r.to_json() for r in loaded.rooms] == [r.to_json() for r in scene.rooms]
    assert [o.to_json() for o in loaded.objects] == [o.to_json() for o in scene.objects]
    assert [d.to_json() for d in loaded.doors] == [d.to_json() for d in scene.doors]
    assert loaded.ceiling_height == 2.5
    assert not loaded.is_textured


def test_textured_round_trip_keeps_uvs_and_texels(tmp_path):
    scene = _textured_scene()
    loaded = Scene.load(scene.save(tmp_path / "textured.glb"))
    assert loaded.is_textured
    np.testing.assert_allclose(loaded.mesh.triangles, scene.mesh.triangles, atol=1e-6)
    np.testing.assert_array_equal(loaded.face_texture, scene.face_texture)
    np.testing.assert_allclose(loaded.face_uv[scene.face_texture >= 0],
                               scene.face_uv[scene.face_texture >= 0], atol=1e-6)
    np.testing.assert_array_equal(loaded.textures[0], scene.textures[0])
    same = PanoramaRenderer(scene, 16, 16, threads=1).render([0, 0, 1], 0.0)
    again = PanoramaRenderer(loaded, 16, 16, threads=1).render([0, 0, 1], 0.0)
    np.testing.assert_array_equal(same["rgb"], again["rgb"])


def test_plain_glb_flattens_node_transforms(tmp_path):
    box = trimesh.creation.box(extents=(1, 1, 1))
    graph = trimesh.Scene()
    turn = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])
    turn[:3, 3] = [10, 0, 0]
    graph.add_geometry(box, node_name="moved", geom_name="cube", transform=turn)
    graph.add_geometry(box, node_name="still", geom_name="cube2")
    buffer = io.BytesIO()
    graph.export(buffer, file_type="glb")
    (tmp_path / "plain.glb").write_bytes(buffer.getvalue())
    scene = Scene.load(tmp_path / "plain.glb")
    assert scene.rooms == [] and scene.objects == [] and scene.doors == []
    assert len(scene.mesh.faces) == 24
    np.testing.assert_allclose(scene.bounds, [[-0.5, -0.5, -0.5], [10.5, 0.5, 0.5]], atol=1e-6)


def test_stage_config_frame_and_scale(tmp_path):
    """A z-up, +y-front mesh scaled 2x: source up (z) becomes y, source front (+y) becomes -z."""
    marker = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    graph = trimesh.Scene()
    graph.add_geometry(marker.copy(), node_name="up", geom_name="up",
                       transform=trimesh.transformations.translation_matrix([0, 0, 1]))
    graph.add_geometry(marker.copy(), node_name="front", geom_name="front",
                       transform=trimesh.transformations.translation_matrix([0, 3, 0]))
    buffer = io.BytesIO()
    graph.export(buffer, file_type="glb")
    (tmp_path / "stage.glb").write_bytes(buffer.getvalue())
    (tmp_path / "stage.stage_config.json").write_text(
        json.dumps({"up": [0, 0, 1], "front": [0, 1, 0], "scale": [2, 2, 2]}))
    scene = Scene.load(tmp_path / "stage.glb")
    centres = scene.mesh.triangles.reshape(2, -1, 3).mean(axis=1)  # nodes in name order
    np.testing.assert_allclose(centres[0], [0, 0, -6], atol=1e-5)  # "front"
    np.testing.assert_allclose(centres[1], [0, 2, 0], atol=1e-5)  # "up"


def test_mp3d_layout_gets_habitats_z_up_frame(tmp_path):
    marker = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    marker.apply_translation([0, 0, 1])  # 1 m up in a z-up mesh
    scan = tmp_path / "mp3d" / "abcScan"
    scan.mkdir(parents=True)
    (scan / "abcScan.glb").write_bytes(trimesh.Scene(marker).export(file_type="glb"))
    (tmp_path / "plain.glb").write_bytes(trimesh.Scene(marker).export(file_type="glb"))
    np.testing.assert_allclose(Scene.load(scan / "abcScan.glb").mesh.triangles.reshape(-1, 3).mean(0),
                               [0, 1, 0], atol=1e-6)
    np.testing.assert_allclose(Scene.load(tmp_path / "plain.glb").mesh.triangles.reshape(-1, 3).mean(0),
                               [0, 0, 1], atol=1e-6)


def _floor_is_lowest_big_surface(scene: Scene) -> float:
    """Area-weighted height of the upward-facing surfaces, relative to the mesh's height span."""
    normals, areas = scene.mesh.face_normals, scene.mesh.area_faces
    horizontal = np.abs(normals[:, 1]) > 0.9
    heights = scene.mesh.triangles_center[horizontal, 1]
    lo, hi = scene.bounds[:, 1]
    return float(np.average(heights, weights=areas[horizontal]) - lo) / (hi - lo)


def test_shared_simple_room_is_z_up_converted(external_scenes_dir):
    raw = trimesh.load(external_scenes_dir / "simple_room.glb", force="scene")
    scene = Scene.load(external_scenes_dir / "simple_room.glb")
    raw_extent, extent = raw.bounds[1] - raw.bounds[0], scene.bounds[1] - scene.bounds[0]
    np.testing.assert_allclose(extent, raw_extent[[0, 2, 1]], atol=1e-5)  # source z is our y
    assert extent[1] < extent[0] and extent[1] < extent[2]  # a room: lower than it is wide
    assert _floor_is_lowest_big_surface(scene) < 0.3


def test_shared_stage_floor1_is_scaled_twice(external_scenes_dir):
    raw = trimesh.load(external_scenes_dir / "stage_floor1.glb", force="scene")
    scene = Scene.load(external_scenes_dir / "stage_floor1.glb")
    np.testing.assert_allclose(scene.bounds, 2 * raw.bounds, atol=1e-4)
    assert scene.bounds[1, 0] - scene.bounds[0, 0] == pytest.approx(40.0, abs=0.1)


def test_generated_stage_scene_is_converted_and_renders(stage_scene_file):
    """The z-up room with a stage config (tests/conftest.py): 8 x 6 m, floor at y = 0, 2.5 m walls."""
    scene = Scene.load(stage_scene_file)
    np.testing.assert_allclose(scene.bounds, [[-4, -0.05, -3], [4, 2.5, 3]], atol=1e-5)
    assert _floor_is_lowest_big_surface(scene) < 0.3
    _assert_panorama_sees_the_floor(scene)


@pytest.mark.parametrize("name", ["simple_room", "stage_floor1"])
def test_shared_scenes_render(name, external_scenes_dir):
    _assert_panorama_sees_the_floor(Scene.load(external_scenes_dir / f"{name}.glb"))


def _assert_panorama_sees_the_floor(scene: Scene) -> None:
    """A 32 px panorama on the lowest floor under the scene's centre sees that floor nearby."""
    lo, hi = scene.bounds
    floor = _lowest_floor_under(scene, (lo + hi) / 2)
    frames = PanoramaRenderer(scene, 32, 32, threads=1).render(floor, 0.0)
    assert frames["rgb"].shape == (12, 32, 32, 3) and frames["depth"].shape == (12, 32, 32, 1)
    # the bottom row of every frame sees the floor, nearer than the clip distance
    assert np.all(frames["depth"][:, -1, :, 0] < 0.5)
    assert frames["rgb"][:, -1].mean() > 20


def _lowest_floor_under(scene: Scene, point) -> np.ndarray:
    """Where a downward ray from above `point`'s (x, z) last hits the mesh (the lowest surface)."""
    renderer = PanoramaRenderer(scene, 1, 1, threads=1)
    origin = np.array([[point[0], scene.bounds[1, 1] + 1.0, point[2]]], np.float32)
    down = np.array([[0.0, -1.0, 0.0]], np.float32)
    lowest = None
    while True:
        hit = renderer.embree.run(origin, down, output=1)
        if hit["primID"][0] < 0:
            return lowest
        lowest = origin[0] + hit["tfar"][0] * down[0]
        origin = (lowest + [0.0, -1e-3, 0.0])[None].astype(np.float32)


def test_missing_and_corrupt_files_name_the_file(tmp_path):
    with pytest.raises(SceneError, match="nope.glb"):
        Scene.load(tmp_path / "nope.glb")
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"definitely not a gltf file")
    with pytest.raises(SceneError, match="bad.glb"):
        Scene.load(bad)


def test_bad_sidecar_is_reported(tmp_path):
    path = _annotated_scene().save(tmp_path / "s.glb")
    sidecar = tmp_path / "s.json"
    sidecar.write_text("{broken")
    with pytest.raises(SceneError, match="s.json.*not valid JSON"):
        Scene.load(path)
    sidecar.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(SceneError, match="not a waypoint-vln scene sidecar"):
        Scene.load(path)
    sidecar.write_text(json.dumps({"format": "waypoint-vln-scene", "name": "s", "rooms": [{"id": 0}],
                                   "objects": []}))
    with pytest.raises(SceneError, match="s.json.*room or object"):
        Scene.load(path)


def test_face_colors_must_match_faces():
    tris = _box_triangles([0, 0, 0], [1, 1, 1])
    with pytest.raises(SceneError, match="face_colors"):
        Scene(name="x", mesh=_mesh(tris), face_colors=np.zeros((3, 3), np.uint8))


def test_room_at_polygons_and_levels():
    l_shape = Room(0, "hallway", [[0, 0], [4, 0], [4, 1], [1, 1], [1, 4], [0, 4]])
    upstairs = Room(1, "bedroom", [[0, 0], [4, 0], [4, 4], [0, 4]], floor_y=3.0, level=1)
    scene = _annotated_scene()
    scene.rooms = [l_shape, upstairs]
    assert scene.room_at(0.5, 3.0, y=0.0) is l_shape
    assert scene.room_at(3.0, 3.0, y=0.0) is None  # outside the L, and upstairs is above
    assert scene.room_at(3.0, 3.0, y=3.0) is upstairs
    assert scene.room_at(0.5, 0.5, y=3.2) is upstairs
    assert scene.room_at(10.0, 10.0) is None
    assert l_shape.area == pytest.approx(7.0)


def test_map_draws_rooms_objects_doors_and_walkable_area():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    house = generate_house(2)
    grid = WalkableGrid.from_mesh(house.mesh)
    fig, ax = plt.subplots()
    draw_scene_map(ax, house, grid)
    draw_pose(ax, [0.0, 0.0, 0.0], 0.5)
    assert len(ax.patches) == len(house.rooms) + len(house.objects)
    assert len(ax.images) == 1 and ax.images[0].get_array().shape[:2] == grid.walkable.shape
    assert len([t for t in ax.texts if t.get_text() in {r.type for r in house.rooms}]) == len(house.rooms)
    assert ax.get_ylim()[0] > ax.get_ylim()[1]  # -z up
    plt.close(fig)


def test_cli_generate_and_show(tmp_path):
    from typer.testing import CliRunner

    from waypoint_vln.cli import app

    runner = CliRunner()
    result = runner.invoke(app, ["scene", "generate", "--seed", "3", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "house_0003.glb").exists() and (tmp_path / "house_0003.json").exists()
    picture = tmp_path / "show.png"
    result = runner.invoke(app, ["scene", "show", str(tmp_path / "house_0003.glb"), "--out", str(picture),
                                 "--size", "16", "--heading", "90"])
    assert result.exit_code == 0, result.output
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    result = runner.invoke(app, ["scene", "show", str(tmp_path / "missing.glb"), "--out", str(picture)])
    assert result.exit_code == 2 and "missing.glb" in result.output
