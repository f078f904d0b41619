"""Ground-truth traversability of a park: where a ground robot may drive, and shortest paths through it.

This is the simulator's privileged knowledge, used for evaluation and by the scripted expert; learned policies
never see it.

The map is a raster aligned with the orthophoto (north row first, pixel (row, col) centred at
((col + .5) * res, H - (row + .5) * res) in the park's local frame, as `Park.surface`). A pixel is blocked when
its surface cannot be driven on (water, the works area), the terrain is too steep, it lies in the fence band
along the park edge, or it is within `robot_radius_m` of an object footprint. Moving agents are not in it.

Paths are searched on a coarser planning grid (conservatively downsampled: a planning cell is free only if every
pixel it covers is free) and then string-pulled against the fine raster, so their length is close to the true
any-angle shortest path rather than the 8-connected overestimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.geo import GeoFrame, write_geotiff
from kiterunner.world.park import Park, Surface


class NoPathError(KiterunnerError):
    """No obstacle-free path joins the start and the goal."""


def _default_surface_costs() -> dict:
    inf = float("inf")
    return {"LAWN": 1.3, "PAVED": 1.0, "ROAD": 1.0, "DIRT": 1.0, "MEADOW": 1.3, "DITCH": 1.6,
            "WATER": inf, "WORKS": inf}


@dataclass(frozen=True)
class TraversabilityConfig:
    """How the ground truth is derived from a park. `surface_costs` maps Surface names to per-metre costs
    (inf = not traversable); names left out take the defaults, and the string "inf" is accepted (JSON)."""

    robot_radius_m: float = 0.3
    max_slope_deg: float = 22.0
    border_m: float = 1.0
    planning_resolution_m: float = 0.2
    surface_costs: dict = field(default_factory=_default_surface_costs)

    def __post_init__(self) -> None:
        if not 0.0 <= self.robot_radius_m <= 2.0:
            raise ConfigError(f"robot radius must be within 0-2 m, got {self.robot_radius_m}")
        if not 0.0 < self.max_slope_deg < 90.0:
            raise ConfigError(f"max slope must be within (0, 90) degrees, got {self.max_slope_deg}")
        if not 0.0 <= self.border_m <= 50.0:
            raise ConfigError(f"border band must be within 0-50 m, got {self.border_m}")
        if not 0.0 < self.planning_resolution_m <= 5.0:
            raise ConfigError(f"planning resolution must be within (0, 5] m, got {self.planning_resolution_m}")
        if not isinstance(self.surface_costs, dict):
            raise ConfigError(f"surface_costs must be a mapping of surface names to costs, got {self.surface_costs!r}")
        names = {s.name for s in Surface}
        costs = _default_surface_costs()
        for key, value in self.surface_costs.items():
            name = key.name if isinstance(key, Surface) else str(key).upper()
            if name not in names:
                raise ConfigError(f"unknown surface {key!r} in surface_costs: choose from {', '.join(sorted(names))}")
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise ConfigError(f"surface cost for {name} must be a number or 'inf', got {value!r}") from None
            if not v > 0.0:  # also refuses NaN
                raise ConfigError(f"surface cost for {name} must be positive, got {value!r}")
            costs[name] = v
        object.__setattr__(self, "surface_costs", costs)

    def cost_lut(self) -> np.ndarray:
        """float32[256]: per-metre cost of each surface value (unknown values cost 1)."""
        lut = np.ones(256, dtype=np.float32)
        for name, v in self.surface_costs.items():
            lut[Surface[name].value] = v
        return lut


@dataclass
class PlannedPath:
    points: np.ndarray  # [N, 2] local metres, from start to goal
    length_m: float


def _polyline_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()) if len(points) > 1 else 0.0


class _GridFailure(Exception):
    """The search on one planning grid failed; a finer one may still succeed."""


@dataclass
class TraversabilityMap:
    traversable: np.ndarray  # bool [rows, cols], north row first, aligned with the orthophoto at resolution_m
    cost: np.ndarray  # float32 [rows, cols] per-metre cost, inf where not traversable
    surface: np.ndarray  # uint8 [rows, cols] Surface class
    resolution_m: float
    frame: GeoFrame
    config: TraversabilityConfig
    # Lazily computed search structures, keyed by (factor, weighted).
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    # --- queries ------------------------------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        return self.traversable.shape

    def _pixel(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (col, row) of local points."""
        res = self.resolution_m
        return np.asarray(x, dtype=float) / res, (self.frame.height_m - np.asarray(y, dtype=float)) / res

    def _cells_free(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        n_rows, n_cols = self.traversable.shape
        inside = (rows >= 0) & (rows < n_rows) & (cols >= 0) & (cols < n_cols)
        out = np.zeros(np.shape(rows), dtype=bool)
        out[inside] = self.traversable[rows[inside], cols[inside]]
        return out

    def is_free(self, x, y) -> bool | np.ndarray:
        """Whether the pixel containing local (x, y) is traversable; points outside the map are not free."""
        u, v = self._pixel(x, y)
        with np.errstate(invalid="ignore"):
            cols = np.floor(u)
            rows = np.floor(v)
        ok = np.isfinite(cols) & np.isfinite(rows)
        cols = np.where(ok, cols, -1).astype(np.int64)
        rows = np.where(ok, rows, -1).astype(np.int64)
        free = self._cells_free(rows, cols)
        return bool(free) if free.ndim == 0 else free

    def segment_free(self, p, q) -> bool:
        """Whether every raster cell the segment p -> q passes through is traversable (exact cell traversal:
        the segment is cut where it crosses pixel edges; a segment passing exactly through a pixel corner does
        not touch the two pixels beside the corner)."""
        p = np.asarray(p, dtype=float).reshape(2)
        q = np.asarray(q, dtype=float).reshape(2)
        if not (self.is_free(p[0], p[1]) and self.is_free(q[0], q[1])):
            return False
        u0, v0 = self._pixel(p[0], p[1])
        u1, v1 = self._pixel(q[0], q[1])
        du, dv = float(u1 - u0), float(v1 - v0)
        ts = [np.array([0.0, 1.0])]
        for a, d in ((float(u0), du), (float(v0), dv)):
            if d != 0.0:
                lo, hi = min(a, a + d), max(a, a + d)
                k = np.arange(math.floor(lo) + 1, math.ceil(hi), dtype=float)
                if k.size:
                    ts.append((k - a) / d)
        t = np.sort(np.concatenate(ts))
        span = np.diff(t)
        # Pieces shorter than 1e-7 pixel are rounding noise at pixel corners.
        keep = span * max(abs(du), abs(dv)) > 1e-7
        if not keep.any():
            return True
        m = (t[:-1][keep] + t[1:][keep]) * 0.5
        cols = np.floor(u0 + m * du).astype(np.int64)
        rows = np.floor(v0 + m * dv).astype(np.int64)
        return bool(self._cells_free(rows, cols).all())

    def path_free(self, points) -> bool:
        """Whether a polyline (local metres, [N, 2]) stays on traversable ground throughout."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            return False
        if len(pts) == 1:
            return bool(self.is_free(pts[0, 0], pts[0, 1]))
        return all(self.segment_free(pts[i], pts[i + 1]) for i in range(len(pts) - 1))

    # --- planning grid ------------------------------------------------------------------------------------------

    def _factor(self) -> int:
        return max(1, int(round(self.config.planning_resolution_m / self.resolution_m)))

    def _blocks(self, arr: np.ndarray, f: int, pad) -> np.ndarray:
        """arr [rows, cols] -> [R, f, C, f] view of f x f blocks, padded with `pad`."""
        rows, cols = arr.shape
        R, C = -(-rows // f), -(-cols // f)
        if R * f != rows or C * f != cols:
            padded = np.full((R * f, C * f), pad, dtype=arr.dtype)
            padded[:rows, :cols] = arr
            arr = padded
        return arr.reshape(R, f, C, f)

    def _planning_free(self, f: int) -> np.ndarray:
        key = ("free", f)
        if key not in self._cache:
            if f == 1:
                self._cache[key] = self.traversable
            else:
                self._cache[key] = self._blocks(self.traversable, f, False).all(axis=(1, 3))
        return self._cache[key]

    def _labels(self) -> np.ndarray:
        if "labels" not in self._cache:
            labels, _ = ndimage.label(self.traversable, structure=np.ones((3, 3), dtype=bool))
            self._cache["labels"] = labels
        return self._cache["labels"]

    def _planning_costs(self, f: int, weighted: bool) -> np.ndarray:
        key = ("costs", f, weighted)
        if key not in self._cache:
            free = self._planning_free(f)
            if not weighted:
                costs = np.where(free, 1.0, np.inf)
            else:
                if f == 1:
                    surf = self.cost.astype(np.float64)
                else:
                    surf = self._blocks(self.cost, f, np.float32(np.inf)).max(axis=(1, 3)).astype(np.float64)
                if free.all():
                    penalty = 1.0
                else:
                    d = ndimage.distance_transform_edt(free) * (f * self.resolution_m)
                    penalty = 1.0 + 2.0 * np.exp(-d / 0.5)
                costs = np.where(free, surf * penalty, np.inf)
            self._cache[key] = costs
        return self._cache[key]

    def _mcp(self, f: int, weighted: bool):
        from skimage.graph import MCP_Geometric

        key = ("mcp", f, weighted)
        if key not in self._cache:
            self._cache[key] = MCP_Geometric(self._planning_costs(f, weighted), fully_connected=True)
        return self._cache[key]

    def _cell_of(self, p: np.ndarray, f: int) -> tuple[int, int]:
        u, v = self._pixel(p[0], p[1])
        return int(math.floor(float(v) / f)), int(math.floor(float(u) / f))

    def _cell_centres(self, rows, cols, f: int) -> np.ndarray:
        res = self.resolution_m
        rows, cols = np.asarray(rows, dtype=float), np.asarray(cols, dtype=float)
        return np.stack([(cols + 0.5) * f * res, self.frame.height_m - (rows + 0.5) * f * res], axis=-1)

    def _cells_near(self, p: np.ndarray, f: int, radius_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Free planning cells whose centres are within radius_m of p, nearest first: (rows, cols, dist)."""
        free = self._planning_free(f)
        R, C = free.shape
        r0, c0 = self._cell_of(p, f)
        k = int(math.ceil(radius_m / (f * self.resolution_m))) + 1
        rs = np.arange(max(0, r0 - k), min(R, r0 + k + 1))
        cs = np.arange(max(0, c0 - k), min(C, c0 + k + 1))
        if rs.size == 0 or cs.size == 0:
            return np.empty(0, int), np.empty(0, int), np.empty(0)
        rr, cc = np.meshgrid(rs, cs, indexing="ij")
        rr, cc = rr.ravel(), cc.ravel()
        ok = free[rr, cc]
        rr, cc = rr[ok], cc[ok]
        d = np.linalg.norm(self._cell_centres(rr, cc, f) - p, axis=1)
        near = d <= radius_m
        order = np.argsort(d[near], kind="stable")
        return rr[near][order], cc[near][order], d[near][order]

    def _snap(self, p: np.ndarray, what: str) -> np.ndarray:
        """A free point for p: p itself, else the centre of the nearest free planning cell within 1 m."""
        if self.is_free(p[0], p[1]):
            return p
        for f in dict.fromkeys((self._factor(), 1)):
            rr, cc, _ = self._cells_near(p, f, 1.0)
            if rr.size:
                return self._cell_centres(rr[0], cc[0], f)
        raise ValueError(f"{what} ({p[0]:.2f}, {p[1]:.2f}) is not traversable and no free cell lies within 1 m")

    def _connect(self, p: np.ndarray, f: int) -> tuple[int, int]:
        """The nearest free planning cell (within 1 m) whose centre p sees on the fine raster."""
        rr, cc, _ = self._cells_near(p, f, max(1.0, 1.5 * f * self.resolution_m))
        for r, c in zip(rr[:16], cc[:16]):
            if self.segment_free(p, self._cell_centres(r, c, f)):
                return int(r), int(c)
        raise _GridFailure

    # --- path search --------------------------------------------------------------------------------------------

    def optimal_path(self, start, goal, *, weighted: bool = False) -> PlannedPath:
        """Shortest obstacle-free path from start to goal (local metres).

        weighted=False: the geometric shortest path (the straight segment when it is free).
        weighted=True: minimises surface cost x length plus a clearance penalty near obstacles (the scripted
        expert's preference for paths and trails); the grid path is smoothed, not string-pulled.
        A start or goal inside an obstacle is moved to the nearest free planning cell within 1 m (the path then
        begins or ends there), else ValueError; NoPathError when the two are not connected."""
        s = np.asarray(start, dtype=float).reshape(2)
        g = np.asarray(goal, dtype=float).reshape(2)
        s = self._snap(s, "start")
        g = self._snap(g, "goal")
        if not weighted and self.segment_free(s, g):
            return PlannedPath(np.stack([s, g]), float(np.linalg.norm(g - s)))
        labels = self._labels()
        ls = labels[self._cell_of(s, 1)]
        lg = labels[self._cell_of(g, 1)]
        if ls == 0 or ls != lg:
            raise NoPathError(f"no traversable path from ({s[0]:.2f}, {s[1]:.2f}) to ({g[0]:.2f}, {g[1]:.2f})")
        for f in dict.fromkeys((self._factor(), 1)):
            try:
                return self._search(s, g, f, weighted)
            except _GridFailure:
                continue
        raise NoPathError(f"no traversable path from ({s[0]:.2f}, {s[1]:.2f}) to ({g[0]:.2f}, {g[1]:.2f})")

    def _search(self, s: np.ndarray, g: np.ndarray, f: int, weighted: bool) -> PlannedPath:
        cs, cg = self._connect(s, f), self._connect(g, f)
        mcp = self._mcp(f, weighted)
        cum, _ = mcp.find_costs([cs], [cg])
        if not np.isfinite(cum[cg]):
            raise _GridFailure
        try:
            cells = np.asarray(mcp.traceback(cg))
        except ValueError:
            raise _GridFailure from None
        centres = self._cell_centres(cells[:, 0], cells[:, 1], f)
        pts = np.vstack([s, centres, g])
        pts = self._smooth(pts) if weighted else self._tighten(self._string_pull(pts))
        pts = _drop_redundant(pts)
        return PlannedPath(pts, _polyline_length(pts))

    def _string_pull(self, pts: np.ndarray, lookahead: int = 8) -> np.ndarray:
        """Greedy any-angle shortcutting: from each anchor jump to the farthest point it sees, scanning ahead
        until `lookahead` points in a row are hidden. Consecutive input points must see each other."""
        n = len(pts)
        out = [pts[0]]
        a = 0
        while a < n - 1:
            best = a + 1
            j, misses = a + 2, 0
            while j < n and misses < lookahead:
                if self.segment_free(pts[a], pts[j]):
                    best, misses = j, 0
                else:
                    misses += 1
                j += 1
            out.append(pts[best])
            a = best
        return np.asarray(out)

    def _tighten(self, pts: np.ndarray, passes: int = 3, steps: int = 7) -> np.ndarray:
        """Pulls each bend of a string-pulled path towards the chord of its neighbours, as far as the fine raster
        allows (bisection), so bends hug the obstacle corners instead of planning-cell centres. Every accepted
        move keeps both adjacent segments free."""
        pts = [np.asarray(p, dtype=float) for p in pts]
        for _ in range(passes):
            moved = False
            i = 1
            while i < len(pts) - 1:
                a, b, c = pts[i - 1], pts[i], pts[i + 1]
                if self.segment_free(a, c):
                    del pts[i]
                    moved = True
                    continue
                e = c - a
                t = float(np.clip((b - a) @ e / max(e @ e, 1e-18), 0.0, 1.0))
                target = a + t * e
                lo, hi = 0.0, 1.0
                for _ in range(steps):
                    mid = 0.5 * (lo + hi)
                    cand = b + mid * (target - b)
                    if self.segment_free(a, cand) and self.segment_free(cand, c):
                        lo = mid
                    else:
                        hi = mid
                if lo > 0.0:
                    pts[i] = b + lo * (target - b)
                    moved = moved or lo * np.linalg.norm(target - b) > 1e-3
                i += 1
            if not moved:
                break
        return np.asarray(pts)

    def _smooth(self, pts: np.ndarray, window: int = 5) -> np.ndarray:
        """Moving average of the interior points, keeping a smoothed point only where its segments stay free."""
        n = len(pts)
        if n <= 3:
            return pts
        h = window // 2
        csum = np.vstack([np.zeros((1, 2)), np.cumsum(pts, axis=0)])
        idx = np.arange(n)
        lo, hi = np.maximum(idx - h, 0), np.minimum(idx + h + 1, n)
        avg = (csum[hi] - csum[lo]) / (hi - lo)[:, None]
        out = [pts[0]]
        for i in range(1, n - 1):
            cand = avg[i]
            # Invariant: out[-1] sees pts[i].
            if self.segment_free(out[-1], cand) and self.segment_free(cand, pts[i + 1]):
                out.append(cand)
            else:
                out.append(pts[i])
        out.append(pts[-1])
        return np.asarray(out)

    # --- export -------------------------------------------------------------------------------------------------

    def to_geotiff(self, path: str | Path) -> Path:
        """Two uint8 bands: 1 traversable (1/0), 2 surface class; georeferenced in the park's UTM frame."""
        data = np.stack([self.traversable.astype(np.uint8), self.surface.astype(np.uint8)])
        return write_geotiff(path, data, self.frame.transform(self.resolution_m), self.frame.crs,
                             band_names=("traversable", "surface"))


def _drop_redundant(pts: np.ndarray) -> np.ndarray:
    """Removes repeated points and interior points lying straight between their neighbours."""
    if len(pts) > 1:
        step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        keep = np.concatenate([[True], step > 1e-9])
        keep[-1] = True
        pts = pts[keep]
        if len(pts) > 1 and np.linalg.norm(pts[-1] - pts[-2]) <= 1e-9:
            pts = np.delete(pts, -2, axis=0)
    if len(pts) <= 2:
        return pts
    d0 = pts[1:-1] - pts[:-2]
    d1 = pts[2:] - pts[1:-1]
    cross = np.abs(d0[:, 0] * d1[:, 1] - d0[:, 1] * d1[:, 0])
    dot = (d0 * d1).sum(axis=1)
    scale = np.linalg.norm(d0, axis=1) * np.linalg.norm(d1, axis=1)
    straight = (cross <= 1e-9 * np.maximum(scale, 1e-12)) & (dot > 0)
    return pts[np.concatenate([[True], ~straight, [True]])]


# --- building the map ---------------------------------------------------------------------------------------------


def _resample_surface(surface: np.ndarray, frame: GeoFrame, shape: tuple[int, int], res: float) -> np.ndarray:
    surface = np.asarray(surface, dtype=np.uint8)
    if surface.shape == shape:
        return surface
    rows, cols = shape
    src_rows, src_cols = surface.shape
    xs = (np.arange(cols) + 0.5) * res
    ys_from_top = (np.arange(rows) + 0.5) * res
    c = np.clip((xs / (frame.width_m / src_cols)).astype(np.int64), 0, src_cols - 1)
    r = np.clip((ys_from_top / (frame.height_m / src_rows)).astype(np.int64), 0, src_rows - 1)
    return surface[np.ix_(r, c)]


def _slope_blocked(park: Park, frame: GeoFrame, shape: tuple[int, int], res: float, max_slope_deg: float) -> np.ndarray:
    """Pixels where the terrain gradient (bilinearly upsampled from the elevation grid) is too steep."""
    elev = np.asarray(park.elevation, dtype=np.float64)
    rows, cols = shape
    if elev.ndim != 2 or min(elev.shape) < 2:
        return np.zeros(shape, dtype=bool)
    sp = park.elevation_spacing
    gy, gx = np.gradient(elev, sp)
    grad = np.hypot(gx, gy).astype(np.float32)  # [ny, nx], south row first
    limit = math.tan(math.radians(max_slope_deg))
    if not (grad > limit).any():
        return np.zeros(shape, dtype=bool)
    ny, nx = grad.shape
    fx = np.clip((np.arange(cols) + 0.5) * res / sp, 0.0, nx - 1.000001)
    fy = np.clip((frame.height_m - (np.arange(rows) + 0.5) * res) / sp, 0.0, ny - 1.000001)
    ix, iy = fx.astype(np.int64), fy.astype(np.int64)
    ax, ay = (fx - ix).astype(np.float32), (fy - iy).astype(np.float32)
    along_x = grad[:, ix] * (1 - ax) + grad[:, ix + 1] * ax  # [ny, cols]
    up = along_x[iy] * (1 - ay)[:, None] + along_x[iy + 1] * ay[:, None]  # [rows, cols], north row first
    return up > limit


def _rasterise_footprints(blocked: np.ndarray, objects, frame: GeoFrame, res: float, inflate: float) -> None:
    """Marks every pixel whose centre lies within `inflate` of a footprint (circle or oriented box)."""
    rows, cols = blocked.shape
    H = frame.height_m
    for obj in objects:
        for fp in obj.footprints:
            if fp.shape == "circle":
                ex = ey = fp.r + inflate
            else:
                c, s = abs(math.cos(fp.yaw)), abs(math.sin(fp.yaw))
                ex = c * fp.hx + s * fp.hy + inflate
                ey = s * fp.hx + c * fp.hy + inflate
            c0 = max(0, int(math.floor((fp.x - ex) / res)))
            c1 = min(cols, int(math.ceil((fp.x + ex) / res)) + 1)
            r0 = max(0, int(math.floor((H - fp.y - ey) / res)))
            r1 = min(rows, int(math.ceil((H - fp.y + ey) / res)) + 1)
            if c0 >= c1 or r0 >= r1:
                continue
            dx = (np.arange(c0, c1) + 0.5) * res - fp.x  # [w]
            dy = (H - (np.arange(r0, r1) + 0.5) * res) - fp.y  # [h]
            if fp.shape == "circle":
                rr = fp.r + inflate
                hit = dx[None, :] ** 2 + dy[:, None] ** 2 <= rr * rr
            else:
                c, s = math.cos(fp.yaw), math.sin(fp.yaw)
                u = np.abs(c * dx[None, :] + s * dy[:, None])
                v = np.abs(-s * dx[None, :] + c * dy[:, None])
                ou = np.maximum(u - fp.hx, 0.0)
                ov = np.maximum(v - fp.hy, 0.0)
                hit = ou * ou + ov * ov <= inflate * inflate
            blocked[r0:r1, c0:c1] |= hit


def traversability_map(park: Park, resolution_m: float | None = None,
                       config: TraversabilityConfig | None = None) -> TraversabilityMap:
    """The static ground-truth traversability of a park, on a raster aligned with its orthophoto."""
    config = config or TraversabilityConfig()
    res = float(park.config.ground_resolution_m if resolution_m is None else resolution_m)
    if not res > 0:
        raise ConfigError(f"traversability resolution must be positive, got {resolution_m}")
    frame = park.frame
    shape = frame.raster_shape(res)
    rows, cols = shape
    surface = _resample_surface(park.surface, frame, shape, res)
    surf_cost = config.cost_lut()[surface]

    blocked = ~np.isfinite(surf_cost)
    blocked |= _slope_blocked(park, frame, shape, res, config.max_slope_deg)

    # The fence band along the park edge (pixel centres closer than border_m to an edge).
    if config.border_m > 0:
        xs = (np.arange(cols) + 0.5) * res
        ys = frame.height_m - (np.arange(rows) + 0.5) * res
        bx = (xs < config.border_m) | (xs > frame.width_m - config.border_m)
        by = (ys < config.border_m) | (ys > frame.height_m - config.border_m)
        blocked[by, :] = True
        blocked[:, bx] = True

    # The fenced-off works area, even where the surface raster does not mark it.
    if park.works_area is not None:
        x0, y0, x1, y1 = park.works_area
        xs = (np.arange(cols) + 0.5) * res
        ys = frame.height_m - (np.arange(rows) + 0.5) * res
        in_x = (xs >= x0) & (xs <= x1)
        in_y = (ys >= y0) & (ys <= y1)
        blocked |= in_y[:, None] & in_x[None, :]

    _rasterise_footprints(blocked, park.objects, frame, res, config.robot_radius_m)

    traversable = ~blocked
    cost = np.where(traversable, surf_cost, np.float32(np.inf)).astype(np.float32)
    return TraversabilityMap(traversable=traversable, cost=cost, surface=surface, resolution_m=res,
                             frame=frame, config=config)


def terrain_blocked(park: Park, config: TraversabilityConfig | None = None) -> np.ndarray:
    """Ground the robot physically cannot enter, on the grid of `park.surface`: impassable surfaces (water, the
    works area) and too-steep terrain. Unlike the traversability map it is not inflated and has no objects: the
    simulator checks those exactly."""
    config = config or TraversabilityConfig()
    frame, res = park.frame, park.config.ground_resolution_m
    shape = park.surface.shape
    blocked = ~np.isfinite(config.cost_lut()[park.surface])
    blocked |= _slope_blocked(park, frame, shape, res, config.max_slope_deg)
    return blocked


def optimal_path(park: Park, start, goal, config: TraversabilityConfig | None = None) -> PlannedPath:
    """The shortest obstacle-free path of a park from start to goal (builds the ground-truth map once per call;
    keep a TraversabilityMap for repeated queries)."""
    return traversability_map(park, config=config).optimal_path(start, goal)


def optimal_path_length(park: Park, start, goal, config: TraversabilityConfig | None = None) -> float:
    """The length that path efficiency divides by."""
    return optimal_path(park, start, goal, config).length_m
