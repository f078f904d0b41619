"""Rendering of a park: first-person robot camera views and orthographic UAV / satellite images."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

import kiterunner.world.gl as gl
import mujoco

from kiterunner.errors import RendererUnavailable
from kiterunner.world.park import Park
from kiterunner.world.scene import AGENT_GROUP, RECENT_GROUP, build_scene, place_agents

TILE_PX = 2048
# A first-person view leaves the geoms wholly outside its view frustum in this group, which no option shows, for
# the one render: llvmpipe pays for every geom drawn, seen or not, and most of a park is behind or beside the robot.
CULLED_GROUP = 5


def _quat_yaw_pitch(yaw: float, pitch: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a body turned by yaw about z, then pitched by `pitch` (positive looks down)."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    # q = q_yaw * q_pitch(about body y)
    return (cy * cp, -sy * sp, cy * sp, sy * cp)


class ParkRenderer:
    """Renders one park; holds one compiled model and one GL context per image size."""

    def __init__(self, park: Park, width: int = 96, height: int = 96, fovy_deg: float = 70.0) -> None:
        gl.require_backend()
        if width < 8 or height < 8:
            raise ValueError(f"image size must be at least 8x8, got {width}x{height}")
        self.park = park
        self.width, self.height = width, height
        self.scene = build_scene(park, fpv_fovy_deg=fovy_deg, offscreen=max(TILE_PX, width, height))
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._fpv_option = mujoco.MjvOption()
        # The camera sees what stands there now: the objects placed after the satellite image too (their geom group
        # is off in MuJoCo's default options, which hid them from every first-person view before this line).
        self._fpv_option.geomgroup[RECENT_GROUP] = 1
        assert not self._fpv_option.geomgroup[CULLED_GROUP]
        m = self.scene.model
        self._groups = m.geom_group.copy()
        # Planes and height fields are unbounded (rbound 0): never culled.
        self._cullable = ~np.isin(m.geom_type, (int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_HFIELD)))
        self._placed_t: float | None = None

    def _renderer(self, height: int, width: int) -> mujoco.Renderer:
        key = (height, width)
        if key not in self._renderers:
            try:
                self._renderers[key] = mujoco.Renderer(self.scene.model, height, width)
            except Exception as exc:  # a missing or broken GL stack surfaces here
                raise RendererUnavailable(
                    f"could not open an offscreen OpenGL context ({exc}); install libegl1 libegl-mesa0 "
                    "libgl1-mesa-dri (EGL) or libosmesa6 and set MUJOCO_GL=osmesa") from exc
        return self._renderers[key]

    def _place(self, t: float, agent_poses: np.ndarray | None = None) -> None:
        if agent_poses is not None:
            place_agents(self.scene, self.park, t, agent_poses)
            self._placed_t = None  # not where the loops alone put them at t
        elif self._placed_t != t:
            place_agents(self.scene, self.park, t)
            self._placed_t = t

    def fpv(self, x: float, y: float, yaw: float, t: float = 0.0, camera_height: float = 0.55,
            pitch_deg: float = -6.0, agent_poses: np.ndarray | None = None) -> np.ndarray:
        """The robot camera's RGB view (height x width x 3, uint8) at pose (x, y, yaw) and time t; `agent_poses`
        [n_agents, 3] places the pedestrians and vehicles (default: on their loops at t)."""
        r = self._pose_camera(x, y, yaw, t, camera_height, pitch_deg, agent_poses)
        self._update_fpv_scene(r)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_FOG] = 1
        return r.render().copy()

    def _update_fpv_scene(self, r: mujoco.Renderer) -> None:
        """Build the first-person scene of the posed camera without the geoms outside its view, then give the
        model its geom groups back (the orthophoto and later views draw from the same model)."""
        self._cull_outside_view()
        try:
            r.update_scene(self.scene.data, camera=self.scene.fpv_camera, scene_option=self._fpv_option)
        finally:
            self.scene.model.geom_group[:] = self._groups

    def _cull_outside_view(self) -> None:
        """Put the geoms whose bounding spheres lie wholly outside the robot camera's frustum in CULLED_GROUP.
        The test is conservative, so the image is the same pixel for pixel; it needs the camera pose of the last
        mj_camlight."""
        sc, m = self.scene, self.scene.model
        cam = sc.fpv_camera
        rot = sc.data.cam_xmat[cam].reshape(3, 3)  # columns: the camera's x (right), y (up), z (backwards) axes
        local = (sc.data.geom_xpos - sc.data.cam_xpos[cam]) @ rot  # geom centres in the camera frame
        half_v = math.radians(float(m.cam_fovy[cam])) / 2
        half_h = math.atan(math.tan(half_v) * self.width / self.height)
        radius = m.geom_rbound * 1.01 + 1e-3
        x, y, z = local[:, 0], local[:, 1], local[:, 2]
        outside = ((z > radius)  # wholly behind the camera
                   | (np.abs(x) * math.cos(half_h) + z * math.sin(half_h) > radius)
                   | (np.abs(y) * math.cos(half_v) + z * math.sin(half_v) > radius))
        m.geom_group[outside & self._cullable] = CULLED_GROUP

    def _pose_camera(self, x: float, y: float, yaw: float, t: float, camera_height: float,
                     pitch_deg: float, agent_poses: np.ndarray | None = None) -> mujoco.Renderer:
        """Move agents to time t (or to agent_poses) and the robot camera to the pose; returns the first-person
        renderer."""
        sc = self.scene
        self._place(t, agent_poses)
        z = self.park.height_at(x, y) + camera_height
        sc.data.mocap_pos[sc.robot_mocap] = (x, y, z)
        sc.data.mocap_quat[sc.robot_mocap] = _quat_yaw_pitch(yaw, -math.radians(pitch_deg))
        mujoco.mj_kinematics(sc.model, sc.data)
        mujoco.mj_camlight(sc.model, sc.data)  # camera poses are computed here, not in mj_kinematics
        return self._renderer(self.height, self.width)

    def fpv_object_ids(self, x: float, y: float, yaw: float, t: float = 0.0, camera_height: float = 0.55,
                       pitch_deg: float = -6.0) -> np.ndarray:
        """Per-pixel index into park.objects of the robot camera's view (height x width int32, -1 for ground,
        sky and moving agents), for the same pose arguments as fpv()."""
        sc = self.scene
        r = self._pose_camera(x, y, yaw, t, camera_height, pitch_deg)
        r.enable_segmentation_rendering()
        try:
            self._update_fpv_scene(r)
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        geom_ids, obj_types = seg[..., 0], seg[..., 1]
        is_geom = (obj_types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (geom_ids >= 0)
        body = np.where(is_geom, sc.model.geom_bodyid[np.clip(geom_ids, 0, None)], 0)
        # Bodies 1..len(objects) are the park objects in order (scene.build_scene); others are not objects.
        return np.where((body >= 1) & (body <= len(self.park.objects)), body - 1, -1).astype(np.int32)

    def orthophoto(self, resolution_m: float = 0.1, t: float = 0.0, *, satellite: bool = False) -> np.ndarray:
        """A north-up orthographic top view of the whole park (rows x cols x 3 uint8), rendered in tiles.

        With satellite=True, objects placed after the satellite date are hidden (moving agents stand where
        they were at that time); the caller degrades resolution and colour (see render_satellite)."""
        sc, W = self.scene, self.park.size_m
        n = int(round(W / resolution_m))
        out = np.zeros((n, n, 3), np.uint8)
        self._place(self.park.satellite_time_s if satellite else t)
        option = mujoco.MjvOption()
        option.geomgroup[RECENT_GROUP] = 0 if satellite else 1
        option.geomgroup[AGENT_GROUP] = 1
        cam = sc.top_camera
        ztop = float(self.park.elevation.max()) + 60.0
        for r0 in range(0, n, TILE_PX):
            for c0 in range(0, n, TILE_PX):
                h, w = min(TILE_PX, n - r0), min(TILE_PX, n - c0)
                cx = (c0 + w / 2) * resolution_m
                cy = W - (r0 + h / 2) * resolution_m
                sc.model.cam_pos[cam] = (cx, cy, ztop)
                sc.model.cam_fovy[cam] = h * resolution_m
                mujoco.mj_kinematics(sc.model, sc.data)
                mujoco.mj_camlight(sc.model, sc.data)
                rend = self._renderer(h, w)
                rend.update_scene(sc.data, camera=cam, scene_option=option)
                rend.scene.flags[mujoco.mjtRndFlag.mjRND_FOG] = 0
                rend.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
                out[r0:r0 + h, c0:c0 + w] = rend.render()
        self._placed_t = None
        return out

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def __enter__(self) -> ParkRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def render_orthophoto(park: Park, resolution_m: float = 0.1, t: float = 0.0) -> np.ndarray:
    """The UAV orthophoto of a park at capture time t (default 0 s)."""
    with ParkRenderer(park) as r:
        return r.orthophoto(resolution_m, t)


def degrade_to_satellite(image: np.ndarray, seed: int = 0) -> np.ndarray:
    """Make a top view look like an older, hazier satellite image: different season tint, haze, slight blur."""
    img = image.astype(np.float32) / 255.0
    img = ndimage.gaussian_filter(img, sigma=(0.7, 0.7, 0))
    tint = np.array([1.06, 1.0, 0.86], np.float32)  # drier season
    img = img * tint * 0.88 + 0.1  # haze lifts the blacks and lowers contrast
    rng = np.random.default_rng(seed)
    img += rng.normal(0, 0.015, img.shape[:2] + (1,)).astype(np.float32)
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)


def render_satellite(park: Park, resolution_m: float = 0.5) -> np.ndarray:
    """The park as an earlier, coarser satellite image: no recent objects, vehicles elsewhere, hazier."""
    with ParkRenderer(park) as r:
        return degrade_to_satellite(r.orthophoto(resolution_m, satellite=True), park.config.seed)
