"""Agent pose and collision-aware motion on a `WalkableGrid`.

Conventions (docs/contracts.md): y up, metres; heading h in radians, counter-clockwise about +y
(positive = turn left); forward (-sin h, 0, -cos h); quaternion [x, y, z, w] =
[0, sin(h/2), 0, cos(h/2)]. Motion rules (sub-steps, sliding): docs/navigation.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from waypoint_vln.geometry import wrap_angle
from waypoint_vln.sim.navmesh import WalkableGrid

#: Sub-step length as a fraction of the grid cell (<= 1/2, so no cell is skipped).
SUBSTEP_CELLS = 0.5


@dataclass(frozen=True, eq=False)
class AgentState:
    """Pose: `position` float64[3] world metres (y = floor height), `heading` radians in (-pi, pi]."""

    position: np.ndarray
    heading: float

    def __post_init__(self) -> None:
        position = np.array(self.position, dtype=np.float64).reshape(3)
        position.setflags(write=False)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "heading", wrap_angle(float(self.heading)))

    @property
    def rotation(self) -> list[float]:
        """The heading as a VLN-CE quaternion [x, y, z, w]."""
        return heading_to_quaternion(self.heading)


def forward_vector(heading: float) -> np.ndarray:
    """Unit vector float64[3] the agent faces at `heading` radians: (-sin h, 0, -cos h)."""
    return np.array([-math.sin(heading), 0.0, -math.cos(heading)])


def heading_to_quaternion(heading: float) -> list[float]:
    """[x, y, z, w] rotation about +y by `heading` radians."""
    return [0.0, math.sin(heading / 2), 0.0, math.cos(heading / 2)]


def quaternion_to_heading(quaternion) -> float:
    """Heading (radians, (-pi, pi]) of the forward vector -z rotated by quaternion [x, y, z, w].

    Any rotation is accepted (tilt is ignored); raises ValueError for a malformed quaternion.
    """
    q = np.asarray(quaternion, dtype=np.float64)
    norm = float(np.linalg.norm(q)) if q.shape == (4,) else 0.0
    if not (math.isfinite(norm) and norm > 1e-9):
        raise ValueError(f"quaternion must be 4 finite numbers [x, y, z, w] with non-zero norm, got {quaternion!r}")
    x, y, z, w = q / norm
    # Rotated -z axis = -(third column of the rotation matrix).
    fx = -2 * (x * z + w * y)
    fz = -(1 - 2 * (x * x + y * y))
    if math.hypot(fx, fz) < 1e-9:
        raise ValueError(f"quaternion {quaternion!r} points the agent straight up or down: no heading")
    return wrap_angle(math.atan2(-fx, -fz))


def turn(state: AgentState, angle: float) -> AgentState:
    """The state rotated in place by `angle` radians (positive = counter-clockwise = left)."""
    return AgentState(state.position, state.heading + angle)


def move_forward(grid: WalkableGrid, state: AgentState, distance: float,
                 allow_sliding: bool) -> tuple[AgentState, bool]:
    """Move `distance` metres along the heading (negative = backwards); returns (state, collided).

    The agent advances in sub-steps of at most cell / 2. Without sliding it stops at the last
    walkable sub-step before the first blocked one. With sliding each blocked sub-step is
    replaced by its component along the obstacle boundary (the step minus its part into the
    wall, else its x or z component alone), so the agent glides along walls. `collided` is True
    when any sub-step was blocked. A start off the walkable area is snapped first. The result is
    always on the walkable area; y follows the floor, up and down stairs on a grid of several
    levels (`WalkableGrid.surface_cells`; `distance` is measured in the x-z plane).
    `move_forward_path` also returns the positions passed.
    """
    end, collided, _ = move_forward_path(grid, state, distance, allow_sliding)
    return end, collided


def move_forward_path(grid: WalkableGrid, state: AgentState, distance: float,
                      allow_sliding: bool) -> tuple[AgentState, bool, np.ndarray]:
    """`move_forward`, also returning the positions float64[K, 3] the agent occupied: the
    (snapped) start, then the end of every sub-step taken (at most cell / 2 apart, y = floor of
    each cell); the last one is the final position. Sub-steps after a stop are not listed."""
    if not math.isfinite(distance):
        raise ValueError(f"distance must be finite metres, got {distance}")
    position = np.array(state.position, dtype=np.float64)
    if not grid.is_navigable(position):
        position = grid.snap_point(position)
    count = max(1, int(math.ceil(abs(distance) / (grid.cell * SUBSTEP_CELLS))))
    step = forward_vector(state.heading) * (distance / count)
    path = position + np.arange(0, count + 1)[:, None] * step
    free = grid.steps_are_walkable(path)[1:]
    blocked = int(np.argmin(free)) if not free.all() else count
    visited = path[:blocked + 1]
    collided = blocked < count
    if grid.levels > 1:
        visited[:, 1] = grid.floor_y[grid.surface_cells(visited)]
    if collided and allow_sliding:
        visited = np.vstack([visited, _slide_remaining(grid, visited[-1], step, count - blocked)])
    visited[:, 1] = grid.floor_y[grid.surface_cells(visited)]
    return AgentState(visited[-1], state.heading), collided, visited


def _slide_remaining(grid: WalkableGrid, position: np.ndarray, step: np.ndarray, steps: int) -> np.ndarray:
    """Take `steps` sub-steps of `step` from `position`, sliding each blocked one along the wall;
    returns the positions float64[k, 3] after each sub-step taken (k <= steps; y: the start's,
    the caller sets the floor). On several levels each position is on the level nearest to the
    floor reached so far and no sub-step climbs more than `max_climb`."""
    walkable, normals, floor_y = grid.walkable, grid.boundary_normals, grid.floor_y
    rows, cols, levels = grid.level_rows, walkable.shape[1], grid.levels
    ox, oz, inv = grid.origin[0], grid.origin[1], 1.0 / grid.cell
    x, z, y = float(position[0]), float(position[2]), float(position[1])
    sx, sz = float(step[0]), float(step[2])
    taken: list[tuple[float, float]] = []
    def cell(px: float, pz: float) -> tuple[int, int] | None:
        r, c = math.floor((pz - oz) * inv + 0.5), math.floor((px - ox) * inv + 0.5)
        if not (0 <= r < rows and 0 <= c < cols):
            return None
        return (r, c) if levels == 1 else (int(grid.rows_near_height(r, c, y)), c)

    def free(px: float, pz: float) -> bool:
        """Walkable, reached from (x, z) without squeezing past a blocked corner (and, on
        several levels, without climbing more than `max_climb`)."""
        rc = cell(px, pz)
        if rc is None or not walkable[rc]:
            return False
        if levels > 1 and not abs(float(floor_y[rc]) - y) <= grid.max_climb + 1e-6:
            return False
        r0, c0 = cell(x, z)
        return rc[0] == r0 or rc[1] == c0 or bool(walkable[r0, rc[1]] or walkable[rc[0], c0])

    def advance(px: float, pz: float) -> None:
        nonlocal x, z, y
        if levels > 1:
            y = float(floor_y[cell(px, pz)])
        x, z = px, pz
        taken.append((x, z))

    for _ in range(steps):
        if free(x + sx, z + sz):
            advance(x + sx, z + sz)
            continue
        options = [(sx, 0.0), (0.0, sz)]
        rc = cell(x + sx, z + sz) or cell(x, z)
        if rc is not None:
            nx, nz = normals[rc]
            into_wall = sx * nx + sz * nz
            if into_wall < 0:
                options.append((sx - into_wall * nx, sz - into_wall * nz))
        # Prefer the option that keeps most of the intended motion.
        options.sort(key=lambda v: -(v[0] * sx + v[1] * sz))
        for dx, dz in options:
            if dx * sx + dz * sz > 1e-12 and free(x + dx, z + dz):
                advance(x + dx, z + dz)
                break
        else:
            break
    out = np.full((len(taken), 3), float(position[1]))
    if taken:
        out[:, [0, 2]] = taken
    return out
