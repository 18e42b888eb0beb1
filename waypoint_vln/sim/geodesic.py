"""Geodesic distances and shortest paths on a `WalkableGrid` by fast marching (scikit-fmm).

A distance field holds, per walkable cell centre, the length in metres of the shortest path
inside the walkable area to the nearest goal (goals are rounded to their cell centres); inf
where no goal is reachable. Method and accuracy: docs/navigation.md.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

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

    # ------------------------------------------------------------------ fields
    def distance_field(self, goals) -> np.ndarray:
        """float32[rows, cols]: metres from each cell centre to the nearest goal; inf if unreachable.

        `goals` is a point [3] or points [N, 3]; goals off the walkable area are snapped (up to
        MAX_SNAP_DISTANCE m) or ignored. No usable goal gives an all-inf field.
        """
        points = _as_points(goals, "goals")
        raw = points.tobytes()
        key = self._goal_keys.get(raw)
        if key is None:
            key = self._goal_cells(points)
            if len(self._goal_keys) >= 4 * self.cache_size:
                self._goal_keys.clear()
            self._goal_keys[raw] = key
        return self._field(key)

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
            self._fields.popitem(last=False)
        return field

    def _compute_field(self, key: tuple[int, ...]) -> np.ndarray:
        import skfmm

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

        Steepest 8-neighbour descent of the goal's field, then line-of-sight shortcuts
        (`segment_is_walkable`). Points off the walkable area are replaced by their snapped
        position; y is the floor height at each vertex.
        """
        grid = self.grid
        start = self._on_grid(_as_points(a, "a")[0])
        goals = [g for g in (self._on_grid(p) for p in _as_points(b, "b")) if g is not None]
        empty = np.zeros((0, 3))
        if start is None or not goals:
            return empty
        field = self.distance_field(np.array(goals))
        r, c = (int(v) for v in grid.world_to_cell(start))
        if not math.isfinite(field[r, c]):
            return empty
        cells = _descend(field, r, c)
        end_row, end_col = cells[-1]
        goal_cells = np.stack(grid.world_to_cell(np.array(goals)), -1)
        goal = goals[int(np.argmin(np.abs(goal_cells - [end_row, end_col]).sum(1)))]
        centres = grid.cell_to_world(np.array([rc[0] for rc in cells]), np.array([rc[1] for rc in cells]))
        points = np.vstack([start[None], centres[1:-1], goal[None]]) if len(cells) > 1 else np.stack([start, goal])
        return _shortcut(grid, points)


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


def _descend(field: np.ndarray, r: int, c: int) -> list[tuple[int, int]]:
    """Cells of the steepest 8-neighbour descent (drop per metre) from (r, c) to a field minimum."""
    rows, cols = field.shape
    cells = [(r, c)]
    for _ in range(field.size):
        best, best_slope = None, 0.0
        here = field[r, c]
        for dr, dc in _NEIGHBOURS:
            nr, nc = r + dr, c + dc
            if 0 <= nr < rows and 0 <= nc < cols:
                if dr and dc and not (math.isfinite(field[nr, c]) or math.isfinite(field[r, nc])):
                    continue   # never squeeze between two blocked corner cells
                slope = (here - field[nr, nc]) / (1.4142135623730951 if dr and dc else 1.0)
                if slope > best_slope:
                    best, best_slope = (nr, nc), slope
        if best is None:
            break
        r, c = best
        cells.append(best)
    return cells


def _shortcut(grid: WalkableGrid, points: np.ndarray) -> np.ndarray:
    """String-pull a polyline: keep a vertex only where the straight segment past it is blocked."""
    kept = [points[0]]
    anchor = 0
    for j in range(1, len(points) - 1):
        if not grid.segment_is_walkable(points[anchor], points[j + 1]):
            kept.append(points[j])
            anchor = j
    kept.append(points[-1])
    path = np.array(kept)
    path[:, 1] = grid.cell_to_world(*grid.world_to_cell(path))[:, 1]
    return path
