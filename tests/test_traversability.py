"""Ground-truth traversability on small hand-built parks (no dependence on the park generator)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.geo import read_geotiff
from kiterunner.world.objects import Footprint
from kiterunner.world.park import Park, ParkConfig, ParkObject, Surface
from kiterunner.world.traversability import (
    NoPathError,
    PlannedPath,
    TraversabilityConfig,
    TraversabilityMap,
    traversability_map,
)

RES = 0.1


def make_park(footprints=(), *, size=50.0, res=RES, surface=None, elevation=None, works_area=None) -> Park:
    cfg = ParkConfig(size_m=size, ground_resolution_m=res)
    n = int(round(size / res))
    if surface is None:
        surface = np.full((n, n), Surface.LAWN, dtype=np.uint8)
    if elevation is None:
        elevation = np.zeros((41, 41))
    objects = [ParkObject(i, "rock", "prop", fp.x, fp.y, 0.0, 0.0, "grey", "medium", [], [fp])
               for i, fp in enumerate(footprints)]
    return Park(cfg, elevation, surface, [], objects, [], works_area)


def pixel_centres(m: TraversabilityMap):
    rows, cols = m.traversable.shape
    xs = (np.arange(cols) + 0.5) * m.resolution_m
    ys = m.frame.height_m - (np.arange(rows) + 0.5) * m.resolution_m
    return np.meshgrid(xs, ys)  # X[row, col], Y[row, col]


def box_distance(px, py, cx, cy, hx, hy, yaw):
    """Distance from points to a filled oriented rectangle, computed from its polygon edges (0 inside)."""
    c, s = math.cos(yaw), math.sin(yaw)
    corners = [(cx + c * a - s * b, cy + s * a + c * b) for a, b in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]
    d = np.full(px.shape, np.inf)
    inside = np.ones(px.shape, dtype=bool)
    for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1]):
        ex, ey = bx - ax, by - ay
        t = np.clip(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0, 1)
        d = np.minimum(d, np.hypot(px - ax - t * ex, py - ay - t * ey))
        inside &= (ex * (py - ay) - ey * (px - ax)) >= 0  # counter-clockwise corners: left of every edge
    return np.where(inside, 0.0, d)


# --- the map ----------------------------------------------------------------------------------------------------


def test_circle_blocked_out_to_radius_plus_robot_radius():
    fp = Footprint("circle", 20.03, 31.07, r=0.7)
    m = traversability_map(make_park([fp]))
    X, Y = pixel_centres(m)
    d = np.hypot(X - fp.x, Y - fp.y)
    reach = 0.7 + m.config.robot_radius_m
    near = np.abs(d - reach) > 1e-9
    window = d < reach + 2
    assert np.array_equal(~m.traversable[window & near], (d <= reach)[window & near])
    # Points just inside / outside the inflated circle, in several directions.
    for ang in np.linspace(0, 2 * np.pi, 12, endpoint=False):
        u = np.array([math.cos(ang), math.sin(ang)])
        assert not m.is_free(*(np.array([fp.x, fp.y]) + (reach - 0.08) * u))
        assert m.is_free(*(np.array([fp.x, fp.y]) + (reach + 0.08) * u))
    assert m.traversable.shape == (500, 500)
    assert m.traversable.dtype == bool and m.cost.dtype == np.float32 and m.surface.dtype == np.uint8


def test_oriented_box_blocked_out_to_robot_radius():
    fp = Footprint("box", 24.0, 18.0, hx=2.0, hy=0.5, yaw=0.6)
    cfg = TraversabilityConfig(robot_radius_m=0.35)
    m = traversability_map(make_park([fp]), config=cfg)
    X, Y = pixel_centres(m)
    d = box_distance(X, Y, fp.x, fp.y, fp.hx, fp.hy, fp.yaw)
    clear = np.abs(d - 0.35) > 1e-6
    assert np.array_equal(~m.traversable[clear & (d < 5)], (d <= 0.35)[clear & (d < 5)])
    # Along the box's own axes: the long end and the side.
    c, s = math.cos(fp.yaw), math.sin(fp.yaw)
    for along, across in ((2.0 + 0.35 - 0.07, 0), (2.0 + 0.35 + 0.07, 0), (0, 0.5 + 0.35 - 0.07), (0, 0.5 + 0.35 + 0.07)):
        x, y = fp.x + c * along - s * across, fp.y + s * along + c * across
        assert m.is_free(x, y) == (along + across > (2.35 if along else 0.85))
    # A zero robot radius leaves exactly the box.
    m0 = traversability_map(make_park([fp]), config=TraversabilityConfig(robot_radius_m=0.0, border_m=0.0))
    inside = d == 0
    assert not m0.traversable[inside].any()
    assert m0.traversable[~inside].all()


def test_border_band_blocked():
    m = traversability_map(make_park())
    assert not m.is_free(0.5, 25) and not m.is_free(25, 49.5) and not m.is_free(49.95, 0.05)
    assert m.is_free(1.1, 25) and m.is_free(25, 48.9)
    assert not m.is_free(-1, 25) and not m.is_free(25, 50.5)  # outside the map
    free = m.is_free(np.array([0.5, 10.0, 60.0]), np.array([10.0, 10.0, 10.0]))
    assert free.tolist() == [False, True, False]


def test_water_and_works_blocked():
    n = 500
    surface = np.full((n, n), Surface.LAWN, dtype=np.uint8)
    surface[100:150, 100:200] = Surface.WATER  # y 35-40, x 10-20
    surface[300:320, 300:350] = Surface.WORKS  # y 18-20, x 30-35
    surface[400:410, :] = Surface.PAVED  # y 9-10
    park = make_park(surface=surface, works_area=(5.0, 25.0, 8.0, 28.0))
    m = traversability_map(park)
    assert not m.traversable[100:150, 100:200].any()
    assert not m.traversable[300:320, 300:350].any()
    assert not m.is_free(15, 37) and not m.is_free(32, 19) and not m.is_free(6.5, 26.5)
    assert m.is_free(15, 33) and m.is_free(32, 22) and m.is_free(9, 26.5)
    assert np.isinf(m.cost[120, 150]) and np.isinf(m.cost[310, 320])
    assert m.cost[405, 250] == pytest.approx(1.0) and m.cost[200, 250] == pytest.approx(1.3)
    assert m.surface[120, 150] == Surface.WATER


def test_slope_blocks_steep_half_north_and_east():
    n = 41
    sp = 50.0 / (n - 1)
    iy, ix = np.mgrid[0:n, 0:n]
    x, y = ix * sp, iy * sp
    gentle = math.tan(math.radians(10))
    steep = math.tan(math.radians(35))
    # South row first: the steep part is the north half.
    north = gentle * x + steep * np.maximum(y - 25, 0)
    m = traversability_map(make_park(elevation=north))
    assert m.is_free(10, 10) and m.is_free(40, 20)
    assert not m.is_free(10, 35) and not m.is_free(40, 45)
    X, Y = pixel_centres(m)
    inner = (X > 2) & (X < 48)
    assert m.traversable[inner & (Y > 1) & (Y < 23)].all()
    assert not m.traversable[inner & (Y > 27) & (Y < 49)].any()

    east = gentle * y + steep * np.maximum(x - 25, 0)
    m = traversability_map(make_park(elevation=east))
    assert m.is_free(10, 40) and not m.is_free(40, 40)
    inner = (Y > 2) & (Y < 48)
    assert m.traversable[inner & (X > 1) & (X < 23)].all()
    assert not m.traversable[inner & (X > 27) & (X < 49)].any()
    # A threshold above the steep slope lets it through.
    m = traversability_map(make_park(elevation=east), config=TraversabilityConfig(max_slope_deg=40))
    assert m.is_free(40, 40)


def test_other_resolution_resamples_surface():
    surface = np.full((500, 500), Surface.LAWN, dtype=np.uint8)
    surface[:, 250:] = Surface.WATER
    m = traversability_map(make_park(surface=surface), resolution_m=0.25)
    assert m.traversable.shape == (200, 200) and m.resolution_m == 0.25
    assert m.is_free(10, 10) and not m.is_free(30, 10)
    assert (m.surface[:, 100:] == Surface.WATER).all() and (m.surface[:, :100] == Surface.LAWN).all()


def test_config_validation():
    with pytest.raises(ConfigError):
        TraversabilityConfig(robot_radius_m=-0.1)
    with pytest.raises(ConfigError):
        TraversabilityConfig(robot_radius_m=2.5)
    with pytest.raises(ConfigError):
        TraversabilityConfig(max_slope_deg=0)
    with pytest.raises(ConfigError):
        TraversabilityConfig(max_slope_deg=90)
    with pytest.raises(ConfigError):
        TraversabilityConfig(planning_resolution_m=0)
    with pytest.raises(ConfigError):
        TraversabilityConfig(surface_costs={"LAVA": 1.0})
    with pytest.raises(ConfigError):
        TraversabilityConfig(surface_costs={"LAWN": -1.0})
    cfg = TraversabilityConfig(surface_costs={"lawn": 2.0, "DITCH": "inf"})
    assert cfg.surface_costs["LAWN"] == 2.0 and math.isinf(cfg.surface_costs["DITCH"])
    assert math.isinf(cfg.surface_costs["WATER"]) and cfg.surface_costs["PAVED"] == 1.0
    assert issubclass(NoPathError, KiterunnerError)


# --- paths --------------------------------------------------------------------------------------------------------


def test_straight_line_when_free():
    m = traversability_map(make_park([Footprint("circle", 25, 40, r=1.0)]))
    p = m.optimal_path((5.0, 5.0), (44.0, 30.0))
    assert isinstance(p, PlannedPath)
    assert p.points.shape == (2, 2)
    assert np.allclose(p.points, [[5, 5], [44, 30]])
    assert p.length_m == pytest.approx(math.hypot(39, 25))


def test_segment_free_sees_thin_obstacles():
    m = traversability_map(make_park([Footprint("box", 25.05, 25, hx=0.02, hy=5)]),
                           config=TraversabilityConfig(robot_radius_m=0.0))
    assert not m.segment_free((20, 25), (30, 25))
    assert not m.segment_free((20, 21), (30, 29.3))
    assert m.segment_free((20, 31), (30, 31))
    assert m.path_free([(20, 31), (30, 31), (30, 20)])
    assert not m.path_free([(20, 31), (30, 31), (20, 20)])


def _shortest_around_wall(s, g, wall_x0, wall_x1, wall_y0, wall_y1, r):
    """Shortest path from s (west) to g (east) around a rectangle inflated by r (a rounded rectangle):
    tangent to the corner arc, along the arc, along the flat end, the arc, tangent to g. Best of both ends."""
    best = np.inf
    for end_y, sign in ((wall_y1, 1.0), (wall_y0, -1.0)):
        total = wall_x1 - wall_x0  # the flat end between the two corner arcs
        for p, cx in ((s, wall_x0), (g, wall_x1)):
            c = np.array([cx, end_y])
            D = np.linalg.norm(np.asarray(p) - c)
            tangent = math.sqrt(D * D - r * r)
            # Angle at the corner between the direction to p and the end's outward normal (0, sign).
            to_p = (np.asarray(p) - c) / D
            between = math.acos(np.clip(to_p @ np.array([0.0, sign]), -1, 1))
            arc = between - math.acos(r / D)
            total += tangent + r * max(arc, 0.0)
        best = min(best, total)
    return best


def test_length_around_wall_close_to_analytic():
    # A wall from y = 15 to 42, 0.2 m thick, at x = 25.
    wall = Footprint("box", 25.0, 28.5, hx=0.1, hy=13.5)
    m = traversability_map(make_park([wall]))
    r = m.config.robot_radius_m
    for s, g in (((20.0, 25.0), (31.0, 27.0)), ((18.0, 40.0), (33.0, 38.0)), ((22.0, 17.5), (26.5, 30.0))):
        p = m.optimal_path(s, g)
        assert m.path_free(p.points)
        assert np.allclose(p.points[0], s) and np.allclose(p.points[-1], g)
        exact = _shortest_around_wall(s, g, 24.9, 25.1, 15.0, 42.0, r)
        assert p.length_m == pytest.approx(_polyline_length(p.points))
        assert exact * 0.99 <= p.length_m <= exact * 1.03, (s, g, p.length_m, exact)


def _polyline_length(points):
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _random_field(seed):
    rng = np.random.default_rng(seed)
    fps = []
    for _ in range(35):
        x, y = rng.uniform(3, 47, 2)
        if rng.random() < 0.5:
            fps.append(Footprint("circle", x, y, r=float(rng.uniform(0.1, 1.8))))
        else:
            fps.append(Footprint("box", x, y, hx=float(rng.uniform(0.05, 4)), hy=float(rng.uniform(0.05, 1.5)),
                                 yaw=float(rng.uniform(0, np.pi))))
    return fps, rng


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_optimal_path_never_crosses_obstacles(seed):
    fps, rng = _random_field(seed)
    m = traversability_map(make_park(fps))
    planned = 0
    while planned < 6:
        s, g = rng.uniform(1.5, 48.5, 2), rng.uniform(1.5, 48.5, 2)
        if not (m.is_free(*s) and m.is_free(*g)):
            continue
        for weighted in (False, True):
            try:
                p = m.optimal_path(s, g, weighted=weighted)
            except NoPathError:
                break
            assert m.path_free(p.points), (seed, s, g, weighted)
            assert np.allclose(p.points[0], s) and np.allclose(p.points[-1], g)
            assert p.length_m >= np.linalg.norm(g - s) - 1e-9
            assert p.length_m == pytest.approx(_polyline_length(p.points))
        else:
            planned += 1


def test_unweighted_shorter_than_weighted_and_near_grid_bound():
    fps, _ = _random_field(5)
    m = traversability_map(make_park(fps))
    s, g = np.array([2.0, 2.0]), np.array([47.0, 46.0])
    assert m.is_free(*s) and m.is_free(*g)
    a = m.optimal_path(s, g)
    b = m.optimal_path(s, g, weighted=True)
    assert a.length_m <= b.length_m + 1e-9
    assert a.length_m < 1.08 * np.linalg.norm(g - s)


def test_no_path_when_goal_enclosed():
    # A closed square pen of walls around (30, 30).
    walls = [Footprint("box", 30, 33, hx=3.2, hy=0.1), Footprint("box", 30, 27, hx=3.2, hy=0.1),
             Footprint("box", 27, 30, hx=0.1, hy=3.2), Footprint("box", 33, 30, hx=0.1, hy=3.2)]
    m = traversability_map(make_park(walls))
    assert m.is_free(30, 30)
    with pytest.raises(NoPathError):
        m.optimal_path((10, 10), (30, 30))
    with pytest.raises(NoPathError):
        m.optimal_path((30, 30), (10, 10), weighted=True)
    # Inside the pen itself there is a path.
    p = m.optimal_path((28.5, 28.5), (31.5, 31.5))
    assert len(p.points) == 2


def test_start_or_goal_inside_obstacle():
    m = traversability_map(make_park([Footprint("circle", 20, 20, r=0.5), Footprint("circle", 35, 35, r=3.0)]))
    # Just inside the inflated circle: snapped to a free cell within 1 m.
    p = m.optimal_path((20.0, 20.7), (10.0, 30.0))
    assert m.path_free(p.points)
    assert np.linalg.norm(p.points[0] - [20.0, 20.7]) <= 1.0
    with pytest.raises(ValueError, match="goal"):
        m.optimal_path((10, 10), (35, 35))
    with pytest.raises(ValueError, match="start"):
        m.optimal_path((35, 35), (10, 10))


def test_weighted_prefers_paved_strip():
    # A V-shaped paved path from (10, 25) up to (25, 31) and down to (40, 25), 1.6 m wide, on lawn.
    n = 500
    X, Y = np.meshgrid((np.arange(n) + 0.5) * RES, 50 - (np.arange(n) + 0.5) * RES)
    verts = np.array([[10.0, 25.0], [25.0, 31.0], [40.0, 25.0]])
    d = np.full(X.shape, np.inf)
    for a, b in zip(verts[:-1], verts[1:]):
        e = b - a
        t = np.clip(((X - a[0]) * e[0] + (Y - a[1]) * e[1]) / (e @ e), 0, 1)
        d = np.minimum(d, np.hypot(X - a[0] - t * e[0], Y - a[1] - t * e[1]))
    surface = np.where(d <= 0.8, Surface.PAVED, Surface.LAWN).astype(np.uint8)
    m = traversability_map(make_park(surface=surface))
    s, g = (10.0, 25.0), (40.0, 25.0)

    straight = m.optimal_path(s, g)
    assert len(straight.points) == 2 and straight.length_m == pytest.approx(30.0)

    p = m.optimal_path(s, g, weighted=True)
    assert m.path_free(p.points)
    # Fraction of the path length on the paved strip.
    seg = np.diff(p.points, axis=0)
    fine = np.concatenate([p.points[i] + np.linspace(0, 1, 50, endpoint=False)[:, None] * seg[i]
                           for i in range(len(seg))])
    on_paved = np.array([m.surface[int((50 - y) / RES), int(x / RES)] == Surface.PAVED for x, y in fine])
    assert on_paved.mean() > 0.8
    assert p.points[:, 1].max() > 29.5
    assert p.length_m > 31.0


def test_to_geotiff_round_trip(tmp_path):
    surface = np.full((500, 500), Surface.LAWN, dtype=np.uint8)
    surface[50:100, 50:300] = Surface.WATER
    surface[200:220, :] = Surface.PAVED
    m = traversability_map(make_park([Footprint("circle", 30, 20, r=1.0)], surface=surface))
    out = m.to_geotiff(tmp_path / "trav.tif")
    r = read_geotiff(out, bands=2)
    assert r.crs is not None and r.crs == m.frame.crs
    assert r.band_names == ("traversable", "surface")
    assert r.data.dtype == np.uint8
    assert np.array_equal(r.data[0], m.traversable.astype(np.uint8))
    assert np.array_equal(r.data[1], m.surface)
    assert r.resolution_m == pytest.approx(RES)
    e0, n0 = m.frame.origin_utm
    assert r.transform.c == pytest.approx(e0) and r.transform.f == pytest.approx(n0 + 50.0)


def test_performance_smoke_200m_park():
    rng = np.random.default_rng(7)
    fps = []
    for _ in range(500):
        x, y = rng.uniform(3, 197, 2)
        if rng.random() < 0.5:
            fps.append(Footprint("circle", x, y, r=float(rng.uniform(0.1, 1.5))))
        else:
            fps.append(Footprint("box", x, y, hx=float(rng.uniform(0.05, 3)), hy=float(rng.uniform(0.05, 1.2)),
                                 yaw=float(rng.uniform(0, np.pi))))
    n = 161
    iy, ix = np.mgrid[0:n, 0:n] * (200.0 / (n - 1))
    elevation = 2.0 * np.sin(ix / 20.0) * np.cos(iy / 25.0)
    park = make_park(fps, size=200.0, elevation=elevation,
                     surface=np.full((2000, 2000), Surface.LAWN, dtype=np.uint8))
    m = traversability_map(park)
    assert m.traversable.shape == (2000, 2000)
    p = m.optimal_path((3.0, 3.0), (197.0, 190.0))
    assert m.path_free(p.points)


def test_narrow_gap_found_on_fine_raster():
    # A wall across the park with a two-pixel gap (y 24.9-25.1) that straddles planning cells: the conservative
    # 0.2 m planning grid sees no gap, the fine raster does.
    walls = [Footprint("box", 25.0, 12.7, hx=0.1, hy=12.2), Footprint("box", 25.0, 37.3, hx=0.1, hy=12.2)]
    m = traversability_map(make_park(walls), config=TraversabilityConfig(robot_radius_m=0.0))
    assert m.is_free(25.0, 25.0) and not m.is_free(25.0, 25.15) and not m.is_free(25.0, 24.85)
    p = m.optimal_path((20.0, 25.0), (30.0, 30.0))
    assert m.path_free(p.points)
    assert p.length_m == pytest.approx(5.0 + math.hypot(5.0, 5.0), rel=0.02)
