"""`waypoint-vln bench sim`: rendering and geodesic speed (fields defined in docs/sim.md).

Rendering is measured on procedural house seed 0 at random navigable poses (fixed seed), with 2
render threads; the raw Embree baseline casts exactly the rays and queries of the same poses with
the same thread split, its directions and origins prepared outside the timer, interleaved with
the renders (at 64 px and at paper scale).
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import trimesh

from waypoint_vln.builtin.layout import generate_house
from waypoint_vln.sim.geodesic import GeodesicOracle
from waypoint_vln.sim.navmesh import WalkableGrid
from waypoint_vln.sim.render import PanoramaRenderer

BENCH_SEED = 0
THREADS = 2
PAPER_RGB, PAPER_DEPTH = 224, 256
FLOOR_SIDE = 20.0  # metres, the empty floor of the geodesic benchmark
FLOOR_CELL = 0.05  # metres


def _poses(grid, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, float]]:
    return [(grid.sample_navigable_point(rng), float(rng.uniform(-math.pi, math.pi))) for _ in range(n)]


def _raw_casts(renderer) -> list[tuple[tuple[int, int], dict]]:
    """The casts `renderer.render` makes, as (ray layout size, `EmbreeScene.run` keywords): one
    full-output cast when RGB and depth share a size, else hit ids for RGB (full output when
    textured) and distances for depth."""
    if renderer.rgb_size == renderer.depth_size:
        return [(renderer.rgb_size, {"output": 1})]
    rgb_query = {"output": 1} if renderer.scene.is_textured else {"query": "INTERSECT"}
    return [(renderer.rgb_size, rgb_query), (renderer.depth_size, {"query": "DISTANCE"})]


def _time_render_and_raw(renderer, poses) -> tuple[float, float]:
    """(render, bare Embree) seconds per panorama over the same poses, interleaved pose by pose
    so that changes in the machine's load affect both alike. Bare Embree: `EmbreeScene.run`
    over exactly the renderer's rays and queries (`_raw_casts`) with the same split across
    threads (frames in `THREADS` blocks per cast), directions and origins prepared outside the timer."""
    bounds = np.linspace(0, 12, THREADS + 1).round().astype(int)
    embree = renderer.embree
    render_s = raw_s = 0.0
    with ThreadPoolExecutor(THREADS) as pool:
        for k, (position, heading) in enumerate([poses[0], *poses]):
            chunks = []
            for size, query in _raw_casts(renderer):
                per_frame = size[0] * size[1]
                directions = renderer.directions(size, heading)
                origins = np.empty_like(directions)
                origins[:] = renderer.camera_origin(position)
                chunks += [(origins[a * per_frame:b * per_frame], directions[a * per_frame:b * per_frame], query)
                           for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
            start = time.perf_counter()
            list(pool.map(lambda c: embree.run(c[0], c[1], **c[2]), chunks))
            middle = time.perf_counter()
            renderer.render(position, heading)
            end = time.perf_counter()
            if k > 0:  # the first pose is a warm-up
                raw_s += middle - start
                render_s += end - middle
    return render_s / len(poses), raw_s / len(poses)


def _empty_floor_grid():
    h = FLOOR_SIDE / 2
    floor = trimesh.Trimesh(vertices=[[-h, 0, -h], [h, 0, -h], [h, 0, h], [-h, 0, h]],
                            faces=[[0, 2, 1], [0, 3, 2]], process=False)
    return WalkableGrid.from_mesh(floor, cell=FLOOR_CELL)


def _time_geodesic(quick: bool, rng: np.random.Generator) -> tuple[float, float]:
    """(milliseconds per distance field with a new goal, cached-field queries per second)."""
    grid = _empty_floor_grid()
    oracle = GeodesicOracle(grid, cache_size=4)
    goals = [grid.sample_navigable_point(rng) for _ in range(3 if quick else 10)]
    oracle.distance_field(grid.sample_navigable_point(rng))  # warm-up (imports, allocation)
    field_times = []
    for goal in goals:
        start = time.perf_counter()
        oracle.distance_field(goal)
        field_times.append(time.perf_counter() - start)
    starts = [grid.sample_navigable_point(rng) for _ in range(200 if quick else 2000)]
    goal = goals[-1]
    start = time.perf_counter()
    for a in starts:
        oracle.geodesic_distance(a, goal)
    queries_per_s = len(starts) / (time.perf_counter() - start)
    return 1000.0 * float(np.median(field_times)), queries_per_s


def run(quick: bool = False) -> dict:
    """Flat dict of the sim benchmark fields (see docs/sim.md for definitions and units)."""
    rng = np.random.default_rng(BENCH_SEED)
    scene = generate_house(BENCH_SEED)
    grid = WalkableGrid.from_mesh(scene.mesh)
    poses = _poses(grid, 20 if quick else 200, rng)
    small = PanoramaRenderer(scene, 64, 64, threads=THREADS)
    try:
        render_s, raw_s = _time_render_and_raw(small, poses)
    finally:
        small.close()
    paper = PanoramaRenderer(scene, PAPER_RGB, PAPER_DEPTH, threads=THREADS)
    try:
        paper_s, paper_raw_s = _time_render_and_raw(paper, poses[: 3 if quick else 20])
    finally:
        paper.close()
    field_ms, queries_per_s = _time_geodesic(quick, rng)
    return {
        "pano_per_s_64": 1.0 / render_s,
        "render_s_per_pano_64": render_s,
        "raw_embree_s_per_pano_64": raw_s,
        "render_over_raw_64": render_s / raw_s,
        "raw_embree_mrays_per_s_64": 12 * 64 * 64 / raw_s / 1e6,
        "pano_per_s_paper": 1.0 / paper_s,
        "raw_embree_s_per_pano_paper": paper_raw_s,
        "render_over_raw_paper": paper_s / paper_raw_s,
        "geodesic_field_ms": field_ms,
        "geodesic_queries_per_s": queries_per_s,
        "scene_triangles": int(len(scene.mesh.faces)),
        "render_threads": THREADS,
        "cpu_count": os.cpu_count() or 0,
        "load_avg_1min": os.getloadavg()[0],
        "quick": bool(quick),
    }
