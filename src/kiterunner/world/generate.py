"""Procedural park generation, deterministic in the ParkConfig (kind, seed, size, ...).

structured: a paved path network (a main loop, two crossing paths through a fountain plaza, dead-end branches),
  a service road with vehicles, lawns with trees, benches, light poles, trash cans, an optional pond, and one of each
  structured landmark type.
unstructured: heightfield terrain (hills, ditches), dirt trails and a farm track, bushes, rocks and tree clusters in
  a meadow that looks alike over large areas, and few landmarks.
Both: a fenced-off works area and a few other objects placed after the satellite image was taken (`recent`).
"""

from __future__ import annotations

import math

import numpy as np
from PIL import Image, ImageDraw
from scipy import ndimage

from kiterunner.catalogue import landmark_types, landmark_types_for, prop_colours
from kiterunner.world.objects import build_shape, world_footprints
from kiterunner.world.park import AgentRoute, Park, ParkConfig, ParkObject, PathLine, Surface, resample_polyline

KEEP_RES = 0.5  # metres per cell of the placement keep-out grid


def generate_park(config: ParkConfig) -> Park:
    """Generate the park described by `config`."""
    gen = _StructuredGenerator if config.kind == "structured" else _UnstructuredGenerator
    return gen(config).build()


def _chaikin(points: np.ndarray, iterations: int = 3, closed: bool = False) -> np.ndarray:
    """Corner-cutting smoothing of a polyline."""
    pts = np.asarray(points, dtype=float)
    for _ in range(iterations):
        src = np.vstack([pts, pts[:1]]) if closed else pts
        a, b = src[:-1], src[1:]
        q, r = 0.75 * a + 0.25 * b, 0.25 * a + 0.75 * b
        mid = np.empty((2 * len(a), 2))
        mid[0::2], mid[1::2] = q, r
        pts = mid if closed else np.vstack([pts[:1], mid, pts[-1:]])
    return pts


def _point_at(points: np.ndarray, frac: float) -> tuple[np.ndarray, float]:
    """The point at fraction `frac` of a polyline's length and the tangent heading there."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = frac * cum[-1]
    i = int(np.clip(np.searchsorted(cum, s) - 1, 0, len(seg) - 1))
    f = (s - cum[i]) / max(seg[i], 1e-9)
    p = points[i] + f * (points[i + 1] - points[i])
    d = points[i + 1] - points[i]
    return p, math.atan2(d[1], d[0])


class _Generator:
    """Shared machinery: surface painting, a placement keep-out grid, object and agent creation."""

    landmark_spacing = 20.0

    def __init__(self, config: ParkConfig) -> None:
        self.cfg = config
        self.W = config.size_m
        self.rng = np.random.default_rng(np.random.SeedSequence([config.seed, 0 if config.kind == "structured" else 1]))
        res = config.ground_resolution_m
        self.res = res
        n = int(round(self.W / res))
        self.surface_img = Image.new("L", (n, n), int(self.base_surface))
        self.draw = ImageDraw.Draw(self.surface_img)
        ne = int(round(self.W / config.elevation_spacing_m)) + 1
        self.elevation = np.zeros((ne, ne))
        self.paths: list[PathLine] = []
        self.objects: list[ParkObject] = []
        self.agents: list[AgentRoute] = []
        self.works_area = None
        nk = int(math.ceil(self.W / KEEP_RES))
        # Occupancy of the placement grid: paths, water and placed objects (with their bounding radius).
        self.keepout = np.zeros((nk, nk), bool)

    base_surface = Surface.LAWN

    # -- painting -------------------------------------------------------------------------------------------------
    def _px(self, pts: np.ndarray) -> list[tuple[float, float]]:
        return [(x / self.res, (self.W - y) / self.res) for x, y in pts]

    def paint_line(self, points: np.ndarray, width: float, surface: Surface, closed: bool = False, keep: bool = True) -> PathLine:
        pts = np.asarray(points, float)
        seq = np.vstack([pts, pts[:1]]) if closed else pts
        wpx = max(1, int(round(width / self.res)))
        self.draw.line(self._px(seq), fill=int(surface), width=wpx, joint="curve")
        for x, y in (seq[0], seq[-1]):
            self.paint_disc(x, y, width / 2, surface, keep=False)
        line = PathLine(pts, width, surface, closed)
        self.paths.append(line)
        if keep:
            self._keep_line(seq, width / 2)
        return line

    def paint_disc(self, x: float, y: float, r: float, surface: Surface, keep: bool = True) -> None:
        cx, cy = x / self.res, (self.W - y) / self.res
        rp = r / self.res
        self.draw.ellipse([cx - rp, cy - rp, cx + rp, cy + rp], fill=int(surface))
        if keep:
            self._keep_disc(x, y, r)

    def paint_polygon(self, pts: np.ndarray, surface: Surface) -> None:
        self.draw.polygon(self._px(pts), fill=int(surface))

    def _keep_disc(self, x: float, y: float, r: float) -> None:
        nk = self.keepout.shape[0]
        i0, i1 = int((x - r) / KEEP_RES), int((x + r) / KEEP_RES) + 1
        j0, j1 = int((y - r) / KEEP_RES), int((y + r) / KEEP_RES) + 1
        i0, j0, i1, j1 = max(i0, 0), max(j0, 0), min(i1, nk), min(j1, nk)
        if i0 >= i1 or j0 >= j1:
            return
        gx = (np.arange(i0, i1) + 0.5) * KEEP_RES
        gy = (np.arange(j0, j1) + 0.5) * KEEP_RES
        inside = (gx[None, :] - x) ** 2 + (gy[:, None] - y) ** 2 <= r * r
        self.keepout[j0:j1, i0:i1] |= inside  # keepout is [iy, ix], south row first

    def _keep_line(self, pts: np.ndarray, half_width: float) -> None:
        for p in resample_polyline(pts, KEEP_RES):
            self._keep_disc(p[0], p[1], half_width)

    def is_clear(self, x: float, y: float, r: float) -> bool:
        """Whether no kept-out cell (paths, water, placed objects) lies within r metres of (x, y)."""
        nk = self.keepout.shape[0]
        i0, i1 = max(int((x - r) / KEEP_RES), 0), min(int((x + r) / KEEP_RES) + 1, nk)
        j0, j1 = max(int((y - r) / KEEP_RES), 0), min(int((y + r) / KEEP_RES) + 1, nk)
        win = self.keepout[j0:j1, i0:i1]
        if not win.any():
            return True
        gx = (np.arange(i0, i1) + 0.5) * KEEP_RES
        gy = (np.arange(j0, j1) + 0.5) * KEEP_RES
        near = (gx[None, :] - x) ** 2 + (gy[:, None] - y) ** 2 <= r * r
        return not (win & near).any()

    def inside(self, x: float, y: float, margin: float) -> bool:
        return margin <= x <= self.W - margin and margin <= y <= self.W - margin

    # -- objects --------------------------------------------------------------------------------------------------
    def add_object(self, type_: str, x: float, y: float, yaw: float, *, colour: str | None = None,
                   size: str | None = None, scale: float = 1.0, recent: bool = False, keep: bool = True) -> ParkObject:
        lt = landmark_types().get(type_)
        if lt is not None:
            category = "landmark"
            colour = colour or str(self.rng.choice(list(lt.colours)))
            size = size if size is not None else str(self.rng.choice(list(lt.sizes)))
            rgb, scale = lt.colours[colour], lt.sizes[size]
        else:
            category = "prop"
            colours = prop_colours(type_)
            colour = colour or str(self.rng.choice(list(colours)))
            size = size or ""
            rgb = colours[colour]
        shape = build_shape(type_, rgb, scale, self.rng)
        feet = world_footprints(shape, x, y, yaw)
        obj = ParkObject(len(self.objects), type_, category, float(x), float(y), float(yaw), 0.0, colour, size,
                         shape.geoms, feet, recent)
        self.objects.append(obj)
        if keep:
            for f in feet:
                self._keep_disc(f.x, f.y, f.bounding_radius() + 0.3)
        return obj

    def try_place(self, type_: str, radius: float, sampler, *, tries: int = 200, spacing_from: list | None = None,
                  spacing: float = 0.0, **kw) -> ParkObject | None:
        """Sample poses from `sampler()` until one is clear of everything kept out (and of `spacing_from`)."""
        for _ in range(tries):
            x, y, yaw = sampler()
            if not self.inside(x, y, radius + 2.0) or not self.is_clear(x, y, radius):
                continue
            if spacing_from and any(math.hypot(o.x - x, o.y - y) < spacing for o in spacing_from):
                continue
            return self.add_object(type_, x, y, yaw, **kw)
        return None

    def beside_path(self, path: PathLine, offset: float, *, frac_range=(0.05, 0.95), face_path: bool = True):
        """A sampler of poses beside a path, `offset` metres from its edge, facing it."""
        def sample():
            p, heading = _point_at(path.points, float(self.rng.uniform(*frac_range)))
            side = 1 if self.rng.random() < 0.5 else -1
            d = path.width / 2 + offset
            nx, ny = -math.sin(heading) * side, math.cos(heading) * side
            yaw = math.atan2(-ny, -nx) if face_path else heading
            return p[0] + nx * d, p[1] + ny * d, yaw
        return sample

    def uniform_sampler(self, margin: float):
        def sample():
            return (float(self.rng.uniform(margin, self.W - margin)), float(self.rng.uniform(margin, self.W - margin)),
                    float(self.rng.uniform(-math.pi, math.pi)))
        return sample

    def scatter(self, type_: str, count: int, radius: float, *, near=None, spread: float = 0.0, **kw) -> None:
        for _ in range(count):
            if near is None:
                sampler = self.uniform_sampler(4.0)
            else:
                cx, cy = near
                def sampler(cx=cx, cy=cy):
                    return (cx + float(self.rng.normal(0, spread)), cy + float(self.rng.normal(0, spread)),
                            float(self.rng.uniform(-math.pi, math.pi)))
            self.try_place(type_, radius, sampler, tries=30, **kw)

    def across_path(self, type_: str, path: PathLine, frac: float, **kw) -> ParkObject:
        """An object standing across a path (gate, road posts): its local y axis spans the path."""
        p, heading = _point_at(path.points, frac)
        return self.add_object(type_, p[0], p[1], heading, keep=False, **kw)

    def works(self, w: float, h: float) -> None:
        """The fenced-off works area: absent from the satellite map."""
        sampler = self.uniform_sampler(15.0)
        for _ in range(300):
            x, y, _ = sampler()
            if self.is_clear(x, y, math.hypot(w, h) / 2 + 2.0):
                break
        else:
            return
        x0, y0, x1, y1 = x - w / 2, y - h / 2, x + w / 2, y + h / 2
        self.works_area = (x0, y0, x1, y1)
        self.paint_polygon(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]), Surface.WORKS)
        for (ax, ay), (bx, by) in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))):
            length = math.hypot(bx - ax, by - ay)
            n = max(1, int(round(length / 2.0)))
            yaw = math.atan2(by - ay, bx - ax)
            for k in range(n):
                f = (k + 0.5) / n
                self.add_object("fence", ax + f * (bx - ax), ay + f * (by - ay), yaw, scale=length / n / 2,
                                recent=True, keep=False)
        self.add_object("container", x, y + h / 4, 0.0, recent=True, keep=False)
        self.add_object("barrier", x - w / 4, y - h / 4, 0.3, recent=True, keep=False)
        self._keep_disc(x, y, math.hypot(w, h) / 2 + 1.0)

    # -- agents ---------------------------------------------------------------------------------------------------
    def pedestrian_along(self, path: PathLine) -> None:
        pts = resample_polyline(path.points, 2.0, closed=path.closed)
        if len(pts) < 2:
            return
        lateral = float(self.rng.uniform(-0.35, 0.35)) * path.width
        d = np.gradient(pts, axis=0)
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        pts = pts + lateral * nrm
        if not path.closed:
            # Walk to the end and back.
            lo, hi = sorted(self.rng.uniform(0, 1, 2))
            i0, i1 = int(lo * (len(pts) - 1)), max(int(hi * (len(pts) - 1)), int(lo * (len(pts) - 1)) + 2)
            seg = pts[i0:i1 + 1]
            pts = np.vstack([seg, seg[-2:0:-1]])
        self._add_agent("pedestrian", pts, float(self.rng.uniform(0.8, 1.5)), 0.3)

    def pedestrian_across(self) -> None:
        for _ in range(50):
            a = np.array(self.uniform_sampler(10.0)()[:2])
            b = np.array(self.uniform_sampler(10.0)()[:2])
            if not 25 < np.linalg.norm(b - a) < 90:
                continue
            line = resample_polyline(np.stack([a, b]), 1.0)
            if all(self._free_of_objects(x, y, 0.8) for x, y in line):
                self._add_agent("pedestrian", np.vstack([line, line[-2:0:-1]]), float(self.rng.uniform(0.7, 1.3)), 0.3)
                return

    def _free_of_objects(self, x: float, y: float, r: float) -> bool:
        return all(math.hypot(f.x - x, f.y - y) > f.bounding_radius() + r for o in self.objects for f in o.footprints
                   if abs(f.x - x) < 10 and abs(f.y - y) < 10)

    def vehicle_along(self, points: np.ndarray, lane_offset: float) -> None:
        pts = resample_polyline(points, 2.0)
        d = np.gradient(pts, axis=0)
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        # Drive on the right: out on one side, back on the other.
        out, back = pts - lane_offset * nrm, (pts + lane_offset * nrm)[::-1]
        self._add_agent("vehicle", np.vstack([out, back]), float(self.rng.uniform(2.5, 4.0)), 0.9, half_length=2.1)

    def _add_agent(self, kind: str, pts: np.ndarray, speed: float, radius: float, half_length: float = 0.0) -> None:
        palette = [(0.7, 0.15, 0.15), (0.15, 0.3, 0.7), (0.9, 0.8, 0.2), (0.2, 0.6, 0.3), (0.6, 0.2, 0.6),
                   (0.95, 0.95, 0.95), (0.1, 0.1, 0.1), (0.9, 0.5, 0.1)]
        route = AgentRoute(kind, np.asarray(pts, float), speed, 0.0, radius, half_length,
                           palette[int(self.rng.integers(len(palette)))])
        route.phase_m = float(self.rng.uniform(0, route.loop_length))
        self.agents.append(route)

    def n_pedestrians(self) -> int:
        return int(round(self.cfg.pedestrians_per_hectare * self.W * self.W / 10000.0))

    # -- finishing ------------------------------------------------------------------------------------------------
    def boundary_hedge(self, segment_m: float = 5.0) -> None:
        """A hedge along the park edge: the band the ground truth blocks there is then visible from above and
        from the robot. Added last and without random draws, so the rest of the park does not depend on it."""
        n = max(1, int(round(self.W / segment_m)))
        half = self.W / n / 2
        for k in range(n):
            c = (k + 0.5) * 2 * half
            for x, y, yaw in ((c, 0.5, 0.0), (c, self.W - 0.5, 0.0), (0.5, c, math.pi / 2), (self.W - 0.5, c, math.pi / 2)):
                self.add_object("hedge", x, y, yaw, colour="dark green", scale=half, keep=False)

    def finish(self) -> Park:
        self.boundary_hedge()
        surface = np.asarray(self.surface_img, dtype=np.uint8).copy()
        park = Park(self.cfg, self.elevation, surface, self.paths, self.objects, self.agents, self.works_area)
        for o in self.objects:
            o.z = float(park.height_at(o.x, o.y))
        return park

    def place_landmarks(self, types: list[str], ways: list[PathLine], special: dict | None = None,
                        radii: dict | None = None, extra=None) -> None:
        """Place one landmark of each type beside the ways (or by a type's special samplers first)."""
        placed = [o for o in self.objects if o.category == "landmark"]
        special, radii = special or {}, radii or {}
        # Spread landmarks out, less so in small parks; relax the spacing rather than lose a landmark type.
        spacing = min(self.landmark_spacing, self.W / 7)
        for t in types:
            r = radii.get(t, 1.5)
            samplers = special.get(t, []) + [self.beside_path(w, r + 0.7) for w in ways] + ([extra] if extra else [])
            obj = None
            for relax in (1.0, 0.5, 0.25, 0.0):
                for sampler in samplers:
                    obj = self.try_place(t, r, sampler, tries=60, spacing_from=placed, spacing=spacing * relax)
                    if obj is not None:
                        break
                if obj is not None:
                    break
            if obj is None:
                raise RuntimeError(f"could not place landmark {t!r} in park seed {self.cfg.seed}")
            placed.append(obj)


class _StructuredGenerator(_Generator):
    def build(self) -> Park:
        W, rng = self.W, self.rng
        # Service road along the south and east edges; vehicles drive it.
        road_pts = np.array([[0.04 * W, 0.07 * W], [0.93 * W, 0.07 * W], [0.93 * W, 0.62 * W]])
        road_pts = _chaikin(road_pts, 2)
        road = self.paint_line(road_pts, 6.0, Surface.ROAD)
        # Main loop.
        cx, cy = W * (0.5 + rng.uniform(-0.04, 0.04)), W * (0.56 + rng.uniform(-0.04, 0.04))
        ang = np.linspace(0, 2 * np.pi, 72, endpoint=False)
        rad = 1.0 + sum(rng.uniform(-0.06, 0.06) * np.cos(k * ang + rng.uniform(0, 6.3)) for k in (2, 3, 4))
        loop_pts = np.stack([cx + 0.33 * W * rad * np.cos(ang), cy + 0.3 * W * rad * np.sin(ang)], axis=1)
        loop = self.paint_line(loop_pts, 3.0, Surface.PAVED, closed=True)
        # Two crossing paths through a plaza near the centre.
        plaza = np.array([cx + rng.uniform(-0.05, 0.05) * W, cy + rng.uniform(-0.05, 0.05) * W])
        chords = []
        a0 = rng.uniform(0, np.pi)
        for a in (a0, a0 + np.pi / 2 + rng.uniform(-0.3, 0.3)):
            i, j = int(a / (2 * np.pi) * 72) % 72, int((a + np.pi) / (2 * np.pi) * 72) % 72
            pts = np.array([loop_pts[i], 0.5 * (loop_pts[i] + plaza) + rng.normal(0, 0.02 * W, 2), plaza,
                            0.5 * (loop_pts[j] + plaza) + rng.normal(0, 0.02 * W, 2), loop_pts[j]])
            chords.append(self.paint_line(_chaikin(pts, 2), 2.5, Surface.PAVED))
        self.paint_disc(plaza[0], plaza[1], 9.0, Surface.PAVED)
        # Connectors from the loop down to the road.
        connectors = []
        for xf in (0.3, 0.7):
            k = int(np.argmin(np.abs(loop_pts[:, 0] - xf * W) + 10 * (loop_pts[:, 1] > cy)))
            a = loop_pts[k]
            connectors.append(self.paint_line(np.array([a, [a[0], 0.07 * W]]), 2.5, Surface.PAVED))
        # Dead-end branches outward from the loop, each ending in a small plaza.
        branches = []
        for a in rng.permutation(np.linspace(0.3, 2 * np.pi - 0.3, 6))[:3]:
            k = int(a / (2 * np.pi) * 72) % 72
            start = loop_pts[k]
            direction = (start - np.array([cx, cy])) / np.linalg.norm(start - np.array([cx, cy]))
            end = start + direction * rng.uniform(0.1, 0.13) * W
            end = np.clip(end, 0.08 * W, 0.92 * W)
            if end[1] < 0.15 * W:
                continue
            mid = 0.5 * (start + end) + rng.normal(0, 2.0, 2)
            branches.append(self.paint_line(_chaikin(np.array([start, mid, end]), 2), 2.5, Surface.PAVED))
            self.paint_disc(end[0], end[1], 4.0, Surface.PAVED)
        # A pond in half of the parks.
        if rng.random() < 0.5:
            for _ in range(100):
                px, py = rng.uniform(0.15 * W, 0.85 * W, 2)
                if self.is_clear(px, py, 14.0):
                    e = np.linspace(0, 2 * np.pi, 40, endpoint=False)
                    rx, ry = rng.uniform(6, 10), rng.uniform(4, 7)
                    self.paint_polygon(np.stack([px + rx * np.cos(e), py + ry * np.sin(e)], axis=1), Surface.WATER)
                    self._keep_disc(px, py, max(rx, ry) + 1.0)
                    break
        ways = [loop] + chords + connectors + branches

        # Landmarks.
        self.add_object("fountain", plaza[0], plaza[1], 0.0)
        self.across_path("red_road_post", loop, float(rng.uniform(0.0, 1.0)))
        gate_path = branches[0] if branches else chords[0]
        self.across_path("gate", gate_path, 0.45)
        types = [t.type for t in landmark_types_for("structured") if t.type not in ("fountain", "red_road_post", "gate")]
        special: dict[str, list] = {"parked_car": [self.beside_path(road, 2.8, face_path=False)],
                                    "bus_shelter": [self.beside_path(road, 2.4)]}
        for b in branches:  # branch ends are natural spots for a landmark
            end = b.points[-1]
            special.setdefault("statue", []).append(lambda e=end: (e[0] + rng.normal(0, 1.0), e[1] + rng.normal(0, 1.0), 0.0))
        self.place_landmarks(rng.permutation(types).tolist(), [ways[i] for i in rng.permutation(len(ways))], special,
                             radii={"parked_car": 2.2, "bus_shelter": 1.8, "kiosk": 1.6, "picnic_table": 1.4})

        # Props along the ways.
        for w in ways:
            n = int(w.length() / 22)
            for k in range(n):
                frac = (k + rng.uniform(0.3, 0.7)) / max(n, 1)
                p, heading = _point_at(np.vstack([w.points, w.points[:1]]) if w.closed else w.points, frac)
                side = 1 if k % 2 else -1
                d = w.width / 2 + 0.6
                self.try_place("light_pole", 0.2, lambda p=p, h=heading, s=side, d=d: (
                    p[0] - math.sin(h) * s * d, p[1] + math.cos(h) * s * d, 0.0), tries=1)
            for _ in range(int(w.length() / 35)):
                b = self.try_place("bench", 0.9, self.beside_path(w, 0.9), tries=10)
                if b is not None and rng.random() < 0.5:
                    self.try_place("trash_can", 0.35, lambda b=b: (b.x + 1.5 * math.cos(b.yaw + 1.57), b.y + 1.5 * math.sin(b.yaw + 1.57), 0.0), tries=1)
        for c in connectors:
            end = c.points[-1]
            for dx in (-1.0, 1.0):
                self.add_object("bollard", end[0] + dx * (c.width / 2 + 0.4), end[1] + 3.5, 0.0)
        # Trees in the lawns, and a row along the road.
        n_trees = int(W * W / 450)
        self.scatter("tree", n_trees, 2.2)
        for k in range(int(0.8 * W / 12)):
            x = 0.06 * W + k * 12 + rng.uniform(-1, 1)
            self.try_place("tree", 1.2, lambda x=x: (x, 0.07 * W + 5.5, 0.0), tries=1)

        # Recent changes: works area, a barrier on a crossing path, new props.
        self.works(rng.uniform(12, 18), rng.uniform(9, 13))
        p, heading = _point_at(chords[1].points, float(rng.uniform(0.2, 0.35)))
        self.add_object("barrier", p[0] + 0.6 * math.cos(heading + 1.57), p[1] + 0.6 * math.sin(heading + 1.57),
                        heading + math.pi / 2 + 1.2, recent=True, keep=False)
        self.scatter("bench", 2, 0.9, recent=True)
        self.scatter("container", 1, 3.3, recent=True)

        # Moving agents.
        for k in range(self.n_pedestrians()):
            if k % 4 == 3:
                self.pedestrian_across()
            else:
                self.pedestrian_along(ways[int(rng.integers(len(ways)))])
        for k in range(self.cfg.vehicles):
            self.vehicle_along(road.points, 1.5)
        return self.finish()


class _UnstructuredGenerator(_Generator):
    base_surface = Surface.MEADOW
    landmark_spacing = 30.0

    def build(self) -> Park:
        W, rng = self.W, self.rng
        ne = self.elevation.shape[0]
        sp = W / (ne - 1)
        gy, gx = np.mgrid[0:ne, 0:ne] * sp  # elevation grid coordinates (south row first)
        elev = np.zeros((ne, ne))
        for _ in range(int(8 * (W / 200) ** 2) + 2):
            hx, hy = rng.uniform(0, W, 2)
            s = rng.uniform(15, 45)
            elev += rng.uniform(-2.5, 4.0) * np.exp(-((gx - hx) ** 2 + (gy - hy) ** 2) / (2 * s * s))
        elev += ndimage.gaussian_filter(rng.normal(0, 1, (ne, ne)), 6) * 6.0

        # Dirt trails from edge to edge through the interior, and a wider farm track for vehicles.
        def edge_point():
            side, f = int(rng.integers(4)), rng.uniform(0.15, 0.85) * W
            return [(f, 2.0), (W - 2.0, f), (f, W - 2.0), (2.0, f)][side]
        trails = []
        for _ in range(int(3 * W / 200) + 1):
            a, b = np.array(edge_point()), np.array(edge_point())
            if np.linalg.norm(a - b) < 0.5 * W:
                b = W - a
            mids = [a + (b - a) * f + rng.normal(0, 0.1 * W, 2) for f in (0.33, 0.66)]
            pts = np.clip(_chaikin(np.array([a, *mids, b]), 3), 1.0, W - 1.0)
            trails.append(self.paint_line(pts, 2.0, Surface.DIRT))
        ty = rng.uniform(0.25, 0.75) * W
        track_pts = _chaikin(np.array([[2.0, ty], [0.35 * W, ty + rng.normal(0, 8)], [0.65 * W, ty + rng.normal(0, 8)], [W - 2.0, ty]]), 3)
        track = self.paint_line(track_pts, 4.0, Surface.DIRT)
        ways = trails + [track]

        # Flatten the terrain across trails so they are drivable, then carve ditches that stop short of trails.
        trail_mask = np.zeros((ne, ne), bool)
        for w in ways:
            for p in resample_polyline(w.points, sp / 2):
                i, j = int(round(p[0] / sp)), int(round(p[1] / sp))
                trail_mask[max(j - 1, 0):j + 2, max(i - 1, 0):i + 2] = True
        d_trail = ndimage.distance_transform_edt(~trail_mask) * sp
        smooth = ndimage.gaussian_filter(elev, 4)
        blend = np.clip(1 - (d_trail - 2.0) / 6.0, 0, 1)
        elev = elev * (1 - blend) + smooth * blend
        ditch_depth = np.zeros_like(elev)
        for _ in range(int(2 * W / 200) + 1):
            a = rng.uniform(0.15, 0.85, 2) * W
            d = rng.normal(0, 1, 2)
            d /= np.linalg.norm(d)
            length = rng.uniform(0.35, 0.6) * W
            pts = np.array([a, a + d * length / 2 + rng.normal(0, 10, 2), a + d * length])
            pts = np.clip(resample_polyline(_chaikin(pts, 3), sp / 2), 0.0, W)
            half = rng.uniform(2.0, 2.8)
            dist = np.full_like(elev, np.inf)
            for p in pts:
                dist = np.minimum(dist, np.hypot(gx - p[0], gy - p[1]))
            prof = np.clip(1 - (dist / half) ** 2, 0, None) * rng.uniform(1.2, 1.6)
            ditch_depth = np.maximum(ditch_depth, prof * np.clip((d_trail - 3.0) / 5.0, 0, 1))
            for p in pts[::2]:
                if d_trail[min(int(round(p[1] / sp)), ne - 1), min(int(round(p[0] / sp)), ne - 1)] > 4.0:
                    self.paint_disc(p[0], p[1], half * 0.75, Surface.DITCH, keep=False)
                    self._keep_disc(p[0], p[1], half + 1.0)
        self.elevation = elev - ditch_depth - (elev - ditch_depth).min()

        # Landmarks, mostly by the trails.
        self.across_path("red_road_post", trails[0], float(rng.uniform(0.3, 0.7)))
        self.across_path("gate", trails[-1] if len(trails) > 1 else track, float(rng.uniform(0.3, 0.7)))
        types = [t.type for t in landmark_types_for("unstructured") if t.type not in ("red_road_post", "gate")]
        self.place_landmarks(rng.permutation(types).tolist(), ways, radii={"water_tank": 1.6, "wooden_cabin": 2.6, "hay_bale": 2.2},
                             extra=self.uniform_sampler(10.0))

        # Vegetation: clusters of bushes and trees, scattered rocks; large areas look alike.
        area = (W / 200) ** 2
        for _ in range(int(12 * area)):
            self.scatter("bush", int(rng.integers(4, 10)), 1.6, near=rng.uniform(8, W - 8, 2), spread=5.0)
        for _ in range(int(9 * area)):
            self.scatter("tree", int(rng.integers(4, 10)), 2.0, near=rng.uniform(8, W - 8, 2), spread=6.0)
        self.scatter("bush", int(40 * area), 1.6)
        self.scatter("rock", int(45 * area), 1.3)

        self.works(rng.uniform(12, 18), rng.uniform(9, 13))
        self.scatter("rock", 4, 1.3, recent=True)
        self.scatter("container", 1, 3.3, recent=True)

        for k in range(self.n_pedestrians()):
            if k % 3 == 2:
                self.pedestrian_across()
            else:
                self.pedestrian_along(ways[int(rng.integers(len(ways)))])
        for _ in range(min(self.cfg.vehicles, 1)):
            self.vehicle_along(track.points, 1.0)
        return self.finish()
