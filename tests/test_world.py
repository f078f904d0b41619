"""The park generator, rendering, orthophoto georeference and satellite map."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from kiterunner.geo import read_geotiff
from kiterunner.world import ParkConfig, ParkRenderer, generate_park, traversability_map
from kiterunner.catalogue import describe, landmark_types, landmark_types_for
from kiterunner.world.export import export_world, landmark_viewpoint
from kiterunner.world.park import Surface
from kiterunner.world.render import degrade_to_satellite

KINDS = ("structured", "unstructured")


@pytest.fixture(scope="module", params=KINDS)
def small_park(request):
    return generate_park(ParkConfig(kind=request.param, seed=3, size_m=100))


@pytest.fixture(scope="module")
def renderer(small_park):
    with ParkRenderer(small_park, 64, 64) as r:
        yield r


def _objects_signature(park):
    return [(o.type, round(o.x, 6), round(o.y, 6), round(o.yaw, 6), o.colour, o.size, o.recent) for o in park.objects]


@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_world(kind):
    a = generate_park(ParkConfig(kind=kind, seed=5, size_m=80))
    b = generate_park(ParkConfig(kind=kind, seed=5, size_m=80))
    c = generate_park(ParkConfig(kind=kind, seed=6, size_m=80))
    assert _objects_signature(a) == _objects_signature(b)
    assert np.array_equal(a.surface, b.surface) and np.array_equal(a.elevation, b.elevation)
    assert [r.pose_at(12.3) for r in a.agents] == [r.pose_at(12.3) for r in b.agents]
    assert _objects_signature(a) != _objects_signature(c)


def test_same_seed_same_images():
    park = generate_park(ParkConfig(kind="structured", seed=2, size_m=60))
    images = []
    for _ in range(2):
        with ParkRenderer(generate_park(ParkConfig(kind="structured", seed=2, size_m=60)), 48, 48) as r:
            images.append((r.fpv(20.0, 25.0, 0.4, t=3.0), r.orthophoto(0.5)))
    assert np.array_equal(images[0][0], images[1][0]) and np.array_equal(images[0][1], images[1][1])
    assert park.size_m == 60


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", [0, 11])
def test_every_landmark_type_occurs(kind, seed):
    park = generate_park(ParkConfig(kind=kind, seed=seed, size_m=120))
    types = {o.type for o in park.landmarks}
    assert types == {t.type for t in landmark_types_for(kind)}
    # Descriptions come from catalogue attributes and are unique within a park.
    descriptions = [o.description for o in park.landmarks]
    assert len(set(descriptions)) == len(descriptions)
    for o in park.landmarks:
        lt = landmark_types()[o.type]
        assert o.colour in lt.colours and o.size in lt.sizes
        assert lt.name in o.description


def test_all_catalogue_types_covered_by_the_two_kinds():
    covered = {t.type for k in KINDS for t in landmark_types_for(k)}
    assert covered == set(landmark_types())
    assert {"red_road_post", "solar_panel", "gate"} <= {t.type for t in landmark_types_for("unstructured")}
    assert describe("solar_panel", "blue", "large") == "large blue solar panel"
    assert describe("red_road_post", "red", "") == "red road post"


def test_configurable_up_to_500m():
    park = generate_park(ParkConfig(kind="unstructured", seed=1, size_m=500))
    assert park.surface.shape == (5000, 5000)
    xs = np.array([o.x for o in park.objects])
    assert xs.max() > 400 and len(park.agents) > 20


def test_objects_sit_on_the_terrain():
    park = generate_park(ParkConfig(kind="unstructured", seed=4, size_m=100))
    assert np.ptp(park.elevation) > 1.0  # real relief
    for o in park.objects[:50]:
        assert o.z == pytest.approx(park.height_at(o.x, o.y), abs=1e-9)


def test_unstructured_has_blocked_ditches_or_slopes():
    park = generate_park(ParkConfig(kind="unstructured", seed=2, size_m=200))
    tm = traversability_map(park)
    bare = traversability_map(dataclasses.replace(park, objects=[], works_area=None))
    # Ground blocked by terrain alone (ditch sides, steep slopes, water), not by objects.
    assert (~bare.traversable).mean() > 0.003
    assert (park.surface == Surface.DITCH).any()
    assert tm.traversable.mean() < bare.traversable.mean()


def test_render_shows_the_landmark(small_park, renderer):
    """A view at a landmark changes where the landmark is: it is in the picture, not sky or blank."""
    tmap = traversability_map(small_park)
    rng = np.random.default_rng(0)
    without = dataclasses.replace(small_park, objects=[o for o in small_park.objects if o.category != "landmark"])
    with ParkRenderer(without, 64, 64) as bare:
        checked = 0
        for lm in small_park.landmarks:
            pose = landmark_viewpoint(small_park, tmap, lm, rng)
            if pose is None:
                continue
            img = renderer.fpv(*pose)
            ref = bare.fpv(*pose)
            assert img.std() > 10, "blank image"
            lower = img[32:].reshape(-1, 3).astype(float)
            assert lower[:, 2].mean() < lower[:, 1].mean() + 30, "the lower half should be ground, not sky"
            changed = (np.abs(img.astype(int) - ref.astype(int)).sum(axis=2) > 30).mean()
            assert changed > 0.004, f"{lm.description} not visible from {pose}"
            checked += 1
        assert checked >= len(small_park.landmarks) - 1


def test_pedestrians_are_seen(small_park, renderer):
    a = small_park.agents[0]
    x, y, h = a.pose_at(10.0)
    cam = (x - 4 * math.cos(h + 0.5), y - 4 * math.sin(h + 0.5))
    yaw = math.atan2(y - cam[1], x - cam[0])
    with_agent = renderer.fpv(cam[0], cam[1], yaw, t=10.0)
    # At another time the agent stands elsewhere, so the view changes.
    other_t = 10.0 + a.loop_length / a.speed / 2
    assert not np.array_equal(with_agent, renderer.fpv(cam[0], cam[1], yaw, t=other_t))


def test_the_camera_sees_the_objects_placed_after_the_satellite_image(small_park, renderer):
    """Recent objects (not on the stale satellite map) stand in the world and collide: the robot's camera sees them
    like any other object."""
    recent = [(k, o) for k, o in enumerate(small_park.objects) if o.recent and o.type != "fence"]
    assert recent
    seen = 0
    for k, o in recent:
        for yaw in np.linspace(-math.pi, math.pi, 8, endpoint=False):
            x, y = o.x - 6.0 * math.cos(yaw), o.y - 6.0 * math.sin(yaw)
            ids = renderer.fpv_object_ids(x, y, yaw)
            if (ids == k).mean() > 0.002:
                seen += 1
                break
    assert seen >= len(recent) - 1  # (one may be hidden behind others from every side)


def test_agents_are_rendered_where_given_poses_put_them(small_park, renderer):
    """fpv(agent_poses=...) places the agents there (a simulation whose agents waited for the robot): the loops'
    own poses at t render as the default does, an agent moved out of the park leaves the view, and the next default
    render is back on the loops."""
    changed = []
    for t in (10.0, 40.0, 70.0):
        on_loops = np.array([a.pose_at(t) for a in small_park.agents])
        for k, (x, y, h) in enumerate(on_loops):
            cam = (x - 4 * math.cos(h + 0.5), y - 4 * math.sin(h + 0.5))
            yaw = math.atan2(y - cam[1], x - cam[0])
            default = renderer.fpv(cam[0], cam[1], yaw, t=t)
            assert np.array_equal(renderer.fpv(cam[0], cam[1], yaw, t=t, agent_poses=on_loops), default)
            moved = on_loops.copy()
            moved[k, :2] = (-50.0, -50.0)
            changed.append(not np.array_equal(renderer.fpv(cam[0], cam[1], yaw, t=t, agent_poses=moved), default))
            assert np.array_equal(renderer.fpv(cam[0], cam[1], yaw, t=t), default)
    assert sum(changed) >= len(changed) // 2  # (an agent may stand behind a tree or a wall from there)


@pytest.mark.parametrize("size", [(64, 64), (96, 48)])
def test_culling_the_geoms_outside_the_view_leaves_every_pixel_as_it_was(small_park, size, monkeypatch):
    """The first-person view draws only the geoms whose bounding spheres reach into its frustum (most of a park is
    behind or beside the robot): the colour and object-id images are the same with and without the culling, the
    scene holds fewer geoms, and the model's geom groups are back as they were afterwards."""
    rng = np.random.default_rng(0)
    W = small_park.size_m
    poses = [(rng.uniform(2, W - 2), rng.uniform(2, W - 2), rng.uniform(-math.pi, math.pi)) for _ in range(12)]
    poses += [(o.x + rng.uniform(-2, 2), o.y + rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi))
              for o in small_park.objects[:12]]  # close to an object, which may straddle the frustum's edge
    with ParkRenderer(small_park, *size) as r:
        groups = r.scene.model.geom_group.copy()
        culled = [(r.fpv(x, y, a, t=5.0), r.fpv_object_ids(x, y, a, t=5.0)) for x, y, a in poses]
        drawn_culled = r._renderer(r.height, r.width).scene.ngeom
        assert np.array_equal(r.scene.model.geom_group, groups)
        monkeypatch.setattr(r, "_cull_outside_view", lambda: None)
        whole = [(r.fpv(x, y, a, t=5.0), r.fpv_object_ids(x, y, a, t=5.0)) for x, y, a in poses]
        drawn_whole = r._renderer(r.height, r.width).scene.ngeom
    for (img_c, ids_c), (img_w, ids_w) in zip(culled, whole):
        assert np.array_equal(img_c, img_w) and np.array_equal(ids_c, ids_w)
    assert drawn_culled < drawn_whole


def test_orthophoto_georeferenced_and_shows_paths(tmp_path):
    park = generate_park(ParkConfig(kind="structured", seed=1, size_m=80))
    written = export_world(park, tmp_path, ortho_resolution_m=0.2, satellite_resolution_m=0.8, fpv_size=(48, 48))
    for name in ("ortho.tif", "ortho.png", "satellite.tif", "traversability.tif", "park.json"):
        assert name in written and (tmp_path / name).exists()
    assert any(n.startswith("fpv_") for n in written)
    ortho = read_geotiff(tmp_path / "ortho.tif", bands=3)
    assert ortho.crs.to_epsg() == park.frame.utm_epsg
    assert ortho.rows == 400 and ortho.resolution_m == pytest.approx(0.2)
    # The fountain stands where the georeference says.
    f = park.landmark("fountain")
    e, n = park.frame.local_to_utm(f.x, f.y)
    col, row = ortho.utm_to_pixel(e, n)
    img = ortho.image()
    surf = park.surface[::2, ::2]
    paved, lawn = img[surf == Surface.PAVED].astype(float), img[surf == Surface.LAWN].astype(float)
    assert paved[:, 0].mean() > lawn[:, 0].mean() + 40  # grey paths are redder than green lawns
    centre = img[int(row) - 3:int(row) + 4, int(col) - 3:int(col) + 4].reshape(-1, 3).astype(float).mean(0)
    assert centre[2] > centre[1] - 40  # water or stone of the fountain, not lawn green
    sat = read_geotiff(tmp_path / "satellite.tif", bands=3)
    assert sat.crs == ortho.crs and sat.resolution_m == pytest.approx(0.8)
    trav = read_geotiff(tmp_path / "traversability.tif", bands=2)
    assert trav.crs == ortho.crs and set(np.unique(trav.data[0])) <= {0, 1}


def test_satellite_misses_recent_changes():
    park = generate_park(ParkConfig(kind="structured", seed=0, size_m=200))
    assert park.works_area is not None and any(o.recent for o in park.objects)
    with ParkRenderer(park, 32, 32) as r:
        uav = r.orthophoto(0.5)
        old = r.orthophoto(0.5, satellite=True)
    x0, y0, x1, y1 = park.works_area
    rows = slice(int((200 - y1) / 0.5) + 2, int((200 - y0) / 0.5) - 2)
    cols = slice(int(x0 / 0.5) + 2, int(x1 / 0.5) - 2)
    # The works area (sand-coloured) is in the UAV image and absent (lawn) from the satellite's.
    assert uav[rows, cols, 0].mean() > old[rows, cols, 0].mean() + 40
    sat = degrade_to_satellite(old)
    assert sat.shape == old.shape and not np.array_equal(sat, old)


def test_rendered_objects_match_their_footprints():
    """A rotated object is drawn where its collision footprint is (angles are radians everywhere)."""
    from kiterunner.world.objects import build_shape, world_footprints
    from kiterunner.world.park import ParkObject

    park = generate_park(ParkConfig(kind="structured", seed=1, size_m=60))
    x, y, yaw = 30.0, 30.0, 0.7
    shape = build_shape("container", (0.9, 0.1, 0.9), 1.0, np.random.default_rng(0))
    box = ParkObject(len(park.objects), "container", "prop", x, y, yaw, 0.0, "magenta", "", shape.geoms,
                     world_footprints(shape, x, y, yaw))
    scene = dataclasses.replace(park, objects=[o for o in park.objects if math.hypot(o.x - x, o.y - y) > 8] + [box])
    with ParkRenderer(scene, 16, 16) as r:
        top = r.orthophoto(0.1)

    def colour_at(d_along: float, d_across: float) -> np.ndarray:
        px = x + d_along * math.cos(yaw) - d_across * math.sin(yaw)
        py = y + d_along * math.sin(yaw) + d_across * math.cos(yaw)
        return top[int((60 - py) / 0.1), int(px / 0.1)].astype(int)

    magenta = np.array([230, 25, 230])
    for along, across in ((2.7, 0.0), (-2.7, 0.0), (0.0, 1.0), (0.0, -1.0)):  # inside the 6 x 2.4 m footprint
        assert np.abs(colour_at(along, across) - magenta).sum() < 120
    for along, across in ((0.0, 2.2), (0.0, -2.2), (3.5, 0.0)):  # outside it
        assert np.abs(colour_at(along, across) - magenta).sum() > 200


def test_boundary_hedge_marks_the_edge():
    park = generate_park(ParkConfig(kind="unstructured", seed=3, size_m=60))
    hedges = [o for o in park.objects if o.type == "hedge"]
    assert len(hedges) == 4 * 12
    tm = traversability_map(park)
    assert not tm.is_free(0.7, 30.0) and not tm.is_free(30.0, 59.3)
