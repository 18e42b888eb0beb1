"""Geodesic distances and shortest paths on a `WalkableGrid` by fast marching (scikit-fmm).

A distance field holds, per walkable cell centre, the length in metres of the shortest path
inside the walkable area to the nearest goal (goals are rounded to their cell centres); inf
where no goal is reachable. Method and accuracy: docs/navigation.md.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import skfmm

from waypoint_vln.sim.navmesh import SnapError, WalkableGrid

#: Radius (in cells) of the circle around each goal whose boundary is the zero level set.
_GOAL_RADIUS_CELLS = 1.5
#: Goals and queries off the walkable area are snapped when a walkable cell is this close (m).
MAX_SNAP_DISTANCE = 0.5
_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


class GeodesicOracle:
    """Fast-marching distance fields over one grid, LRU-cached per goal set (`cache_size` fields)."""

    def __init__(self, grid: WalkableGrid, cache_size: int = 32):
        if cache_size < 1:
            raise ValueError(f"cache_size must be >= 1, got {cache_size}")
        self.grid = grid
        self.cache_size = int(cache_size)
        self._fields: OrderedDict[tuple[int, ...], np.ndarray] = OrderedDict()
        self._goal_keys: dict[bytes, tuple[int, ...]] = {}   # exact goal coordinates -> cells
        self._descents: dict[tuple[int, ...], np.ndarray] = {}

    # ------------------------------------------------------------------ fields
    def distance_field(self, goals) -> np.ndarray:
        """float32[rows, cols]: metres from each cell centre to the nearest goal; inf if unreachable.

        `goals` is a point [3] or points [N, 3]; goals off the walkable area are snapped (up to
        MAX_SNAP_DISTANCE m) or ignored. No usable goal gives an all-inf field.
        """
        return self._field(self._key(goals))

    def _key(self, goals) -> tuple[int, ...]:
        points = _as_points(goals, "goals")
        raw = points.tobytes()
        key = self._goal_keys.get(raw)
        if key is None:
            key = self._goal_cells(points)
            if len(self._goal_keys) >= 4 * self.cache_size:
                self._goal_keys.clear()
            self._goal_keys[raw] = key
        return key

    def _goal_cells(self, points: np.ndarray) -> tuple[int, ...]:
        """Sorted flat indices of the walkable cells of goal `points` [N, 3] (snapped where needed)."""
        cols_n = self.grid.shape[1]
        cells = set()
        for point in points:
            snapped = self._on_grid(point)
            if snapped is not None:
                r, c = self.grid.world_to_cell(snapped)
                cells.add(int(r) * cols_n + int(c))
        return tuple(sorted(cells))

    def _on_grid(self, point) -> np.ndarray | None:
        """`point` moved onto the walkable area, or None when nothing walkable is near."""
        try:
            return self.grid.snap_point(point, max_distance=MAX_SNAP_DISTANCE)
        except SnapError:
            return None

    def _field(self, key: tuple[int, ...]) -> np.ndarray:
        field = self._fields.get(key)
        if field is not None:
            self._fields.move_to_end(key)
            return field
        field = self._compute_field(key)
        field.setflags(write=False)
        self._fields[key] = field
        if len(self._fields) > self.cache_size:
            evicted, _ = self._fields.popitem(last=False)
            self._descents.pop(evicted, None)
        return field

    def _descent(self, key: tuple[int, ...]) -> np.ndarray:
        """The steepest-descent successor of every cell of the field of `key` (`_descent_steps`),
        computed on first use and kept as long as the field is cached."""
        steps = self._descents.get(key)
        if steps is None:
            steps = self._descents[key] = _descent_steps(self._field(key))
        return steps

    def _compute_field(self, key: tuple[int, ...]) -> np.ndarray:
        grid = self.grid
        field = np.full(grid.shape, np.inf, dtype=np.float32)
        if not key:
            return field
        goal_rows, goal_cols = np.unravel_index(np.array(key), grid.shape)
        domain = np.isin(grid.islands, np.unique(grid.islands[goal_rows, goal_cols]))
        rows_any, cols_any = np.flatnonzero(domain.any(1)), np.flatnonzero(domain.any(0))
        r0, r1 = max(rows_any[0] - 1, 0), min(rows_any[-1] + 2, grid.shape[0])
        c0, c1 = max(cols_any[0] - 1, 0), min(cols_any[-1] + 2, grid.shape[1])
        inside = domain[r0:r1, c0:c1]
        radius = _GOAL_RADIUS_CELLS
        # phi = (distance to the nearest goal centre) - radius near the goals, +1 elsewhere.
        phi = np.ones(inside.shape)
        reach = int(math.ceil(radius)) + 2
        for gr, gc in zip(goal_rows - r0, goal_cols - c0, strict=True):
            wr0, wr1 = max(gr - reach, 0), min(gr + reach + 1, phi.shape[0])
            wc0, wc1 = max(gc - reach, 0), min(gc + reach + 1, phi.shape[1])
            yy, xx = np.mgrid[wr0 - gr:wr1 - gr, wc0 - gc:wc1 - gc]
            local = np.hypot(yy, xx) - radius
            phi[wr0:wr1, wc0:wc1] = np.minimum(phi[wr0:wr1, wc0:wc1], local)
        distance = skfmm.distance(np.ma.MaskedArray(phi, ~inside), dx=grid.cell)
        values = np.ma.filled(distance.astype(np.float64), np.inf) + radius * grid.cell
        values[~inside] = np.inf
        field[r0:r1, c0:c1] = np.maximum(values, 0.0)
        return field

    # ------------------------------------------------------------------ queries
    def geodesic_distance(self, a, b) -> float:
        """Metres of the shortest walkable path from point `a` to point `b` (or nearest of points b).

        inf when unreachable or when `a` is off the walkable area beyond MAX_SNAP_DISTANCE.
        """
        start = self._on_grid(_as_points(a, "a")[0])
        if start is None:
            return math.inf
        return _lookup(self.grid, self.distance_field(b), start)

    def shortest_path(self, a, b) -> np.ndarray:
        """float64[N, 3] any-angle polyline from `a` to `b` (nearest of points b); [0, 3] if unreachable.

        Steepest 8-neighbour descent of the goal's field through cell centres (a diagonal step
        whose segment is not walkable gets the walkable side cell's centre inserted), then greedy
        farthest-visible shortcuts. Every segment passes `WalkableGrid.segment_is_walkable`.
        Points off the walkable area are replaced by their snapped position; y is the floor
        height at each vertex.
        """
        grid = self.grid
        start = self._on_grid(_as_points(a, "a")[0])
        goals = [g for g in (self._on_grid(p) for p in _as_points(b, "b")) if g is not None]
        empty = np.zeros((0, 3))
        if start is None or not goals:
            return empty
        key = self._key(np.array(goals))
        r, c = (int(v) for v in grid.world_to_cell(start))
        if not math.isfinite(self._field(key)[r, c]):
            return empty
        cells = _descend(self._descent(key), r * grid.shape[1] + c, grid.shape)
        points = _walkable_chain(grid, start, cells, np.array(goals))
        path = _shortcut(grid, points)
        path[:, 1] = grid.cell_to_world(*grid.world_to_cell(path))[:, 1]
        return path


def _as_points(value, name: str) -> np.ndarray:
    points = np.asarray(value, dtype=np.float64)
    if points.ndim == 1:
        points = points[None]
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ValueError(f"{name} must be a point [3] or points [N, 3], got shape {np.shape(value)}")
    return points


def _lookup(grid: WalkableGrid, field: np.ndarray, point: np.ndarray) -> float:
    """Bilinear interpolation of `field` at `point` (nearest cell when a corner is not finite)."""
    fx = (point[0] - grid.origin[0]) / grid.cell
    fz = (point[2] - grid.origin[1]) / grid.cell
    c0, r0 = int(math.floor(fx)), int(math.floor(fz))
    tx, tz = fx - c0, fz - r0
    rows, cols = field.shape
    if 0 <= r0 and r0 + 1 < rows and 0 <= c0 and c0 + 1 < cols:
        corners = field[r0:r0 + 2, c0:c0 + 2].astype(np.float64)
        if np.all(np.isfinite(corners)):
            top = corners[0, 0] * (1 - tx) + corners[0, 1] * tx
            bottom = corners[1, 0] * (1 - tx) + corners[1, 1] * tx
            return float(top * (1 - tz) + bottom * tz)
    r, c = grid.world_to_cell(point)
    return float(field[r, c])


def _descent_steps(field: np.ndarray) -> np.ndarray:
    """int64[rows * cols]: flat index of the 8-neighbour with the steepest drop per metre below
    each cell of `field` (-1 at a minimum or unreachable cell). Never a diagonal step between
    two unreachable corner cells; ties go to the first neighbour in `_NEIGHBOURS` order."""
    rows, cols = field.shape
    padded = np.pad(field, 1, constant_values=np.inf)
    finite = np.isfinite(padded)
    here = field
    best_slope = np.zeros(field.shape, dtype=field.dtype)
    best = np.full(field.shape, -1, dtype=np.int64)
    flat = np.arange(rows * cols, dtype=np.int64).reshape(rows, cols)
    with np.errstate(invalid="ignore"):
        for dr, dc in _NEIGHBOURS:
            there = padded[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols]
            slope = (here - there) / (np.float32(1.4142135623730951) if dr and dc else np.float32(1.0))
            better = slope > best_slope   # False for nan (inf - inf) and -inf (unreachable neighbour)
            if dr and dc:
                better &= finite[1 + dr:1 + dr + rows, 1:1 + cols] | finite[1:1 + rows, 1 + dc:1 + dc + cols]
            best_slope = np.where(better, slope, best_slope)
            best = np.where(better, flat + (dr * cols + dc), best)
    return best.ravel()


def _descend(steps: np.ndarray, start: int, shape: tuple[int, int]) -> np.ndarray:
    """int64[n, 2] (row, col) cells of the steepest descent from flat cell `start` to a minimum."""
    cells = [start]
    for _ in range(steps.size):
        nxt = int(steps[cells[-1]])
        if nxt < 0:
            break
        cells.append(nxt)
    return np.stack(np.unravel_index(np.array(cells), shape), -1)


def _walkable_chain(grid: WalkableGrid, start: np.ndarray, cells: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """float64[M, 3]: start, the centres of the descent `cells` [n, 2], then the goal nearest to
    the last cell; every consecutive segment walkable (`segments_are_walkable`).

    Start and goal lie in the first and last cell, so their segments to those centres stay in
    one cell. A diagonal centre-to-centre step passes exactly through a cell corner, where
    rounding may pick a blocked side cell: those steps go via the centre of a walkable side cell
    (the descent never steps diagonally between two blocked ones). A goal in another cell than
    the last (several goals) is appended only when its segment is walkable.
    """
    centres = grid.cell_to_world(cells[:, 0], cells[:, 1])
    if len(cells) > 1:
        blocked = np.flatnonzero(~grid.segments_are_walkable(centres[:-1], centres[1:]))
        before, after = cells[blocked], cells[blocked + 1]
        use_a = grid.walkable[before[:, 0], after[:, 1]]
        side_rows = np.where(use_a, before[:, 0], after[:, 0])
        side_cols = np.where(use_a, after[:, 1], before[:, 1])
        centres = np.insert(centres, blocked + 1, grid.cell_to_world(side_rows, side_cols), axis=0)
    end = cells[-1]
    goal_cells = np.stack(grid.world_to_cell(goals), -1)
    nearest = int(np.argmin(np.abs(goal_cells - end).sum(1)))
    goal = goals[nearest]
    chain = [start[None], centres]
    if np.array_equal(goal_cells[nearest], end) or grid.segment_is_walkable(centres[-1], goal):
        chain.append(goal[None])
    return np.vstack(chain)


def _shortcut(grid: WalkableGrid, points: np.ndarray) -> np.ndarray:
    """Greedy farthest-visible shortcutting of a polyline whose consecutive segments are walkable.

    From each kept vertex i the next kept vertex is the farthest j with a walkable segment i -> j
    found by vectorised checks: offsets 1, 2, 4, ... (and the last vertex), then up to 16 evenly
    spaced candidates between the last visible and the first blocked offset, repeated until they
    are adjacent (visibility along a path is nearly always a prefix, so this finds the first
    blocked vertex; any chosen segment is checked, so the result is always walkable).
    """
    last = len(points) - 1
    kept = [0]
    while kept[-1] < last:
        kept.append(_farthest_visible(grid, points, kept[-1]))
    return points[kept].copy()


def _farthest_visible(grid: WalkableGrid, points: np.ndarray, i: int) -> int:
    span = len(points) - 1 - i
    offsets = np.unique(np.append(2 ** np.arange(int(math.log2(span)) + 1), span))
    visible = _visible_from(grid, points, i, i + offsets)
    if visible.all():
        return i + span
    first_blocked = int(np.argmin(visible))
    if first_blocked == 0:
        return i + 1   # not reached: consecutive segments are walkable by construction
    lo, hi = i + int(offsets[first_blocked - 1]), i + int(offsets[first_blocked])
    while hi - lo > 1:
        candidates = np.unique(np.linspace(lo, hi, min(hi - lo + 1, 18)).round().astype(np.int64))[1:-1]
        visible = _visible_from(grid, points, i, candidates)
        if visible.all():
            lo = int(candidates[-1])
        else:
            k = int(np.argmin(visible))
            lo, hi = (int(candidates[k - 1]) if k else lo), int(candidates[k])
    return lo


def _visible_from(grid: WalkableGrid, points: np.ndarray, i: int, targets: np.ndarray) -> np.ndarray:
    """bool[len(targets)]: segments points[i] -> points[targets] walkable (sampled from i on, as
    the path is checked and walked)."""
    return grid.segments_are_walkable(np.repeat(points[i:i + 1], len(targets), axis=0), points[targets])
