"""The MuJoCo scene of a park: ground texture, terrain, static objects, moving agents, the robot camera.

Static objects are plain world geoms (group 0, or group 3 when placed after the satellite image, so the satellite
render can hide them); pedestrians and vehicles are mocap bodies moved to their pose at render time; the robot is a
mocap body carrying the first-person camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

import kiterunner.world.gl  # noqa: F401  (selects the GL backend before mujoco is imported)
import mujoco

from kiterunner.world.park import Park, Surface, resample_polyline

RECENT_GROUP = 3
AGENT_GROUP = 2
MAX_TEXTURE = 4096

# Base colours of the ground classes (sRGB 0-1) and the amplitude of their fine and patchy variation.
SURFACE_LOOK = {
    Surface.LAWN: ((0.32, 0.52, 0.2), 0.05, 0.06),
    Surface.PAVED: ((0.63, 0.62, 0.6), 0.03, 0.02),
    Surface.ROAD: ((0.26, 0.26, 0.28), 0.02, 0.01),
    Surface.DIRT: ((0.56, 0.44, 0.3), 0.05, 0.04),
    Surface.MEADOW: ((0.42, 0.5, 0.24), 0.06, 0.08),
    Surface.WATER: ((0.18, 0.33, 0.5), 0.01, 0.02),
    Surface.WORKS: ((0.68, 0.6, 0.46), 0.06, 0.03),
    Surface.DITCH: ((0.3, 0.3, 0.18), 0.04, 0.03),
}


def ground_texture(park: Park, max_size: int = MAX_TEXTURE) -> np.ndarray:
    """An RGB image of the ground (north row first), coloured by surface class with deterministic noise."""
    surface = park.surface
    step = max(1, int(math.ceil(surface.shape[0] / max_size)))
    surface = surface[::step, ::step]
    rows, cols = surface.shape
    rng = np.random.default_rng(park.config.seed + 7919)
    base = np.zeros((len(Surface), 3), np.float32)
    fine = np.zeros(len(Surface), np.float32)
    patch = np.zeros(len(Surface), np.float32)
    for s, (rgb, f, p) in SURFACE_LOOK.items():
        base[s], fine[s], patch[s] = rgb, f, p
    # The works area is drawn as a recent geom over the old ground, so the satellite map (older) can leave it out.
    old_ground = Surface.MEADOW if park.config.kind == "unstructured" else Surface.LAWN
    surface = np.where(surface == Surface.WORKS, np.uint8(old_ground), surface)
    img = base[surface]
    # Patchy variation at a few metres' scale: upsampled coarse noise (cheap at any size).
    metres_per_px = park.size_m / rows
    coarse_n = max(8, int(park.size_m / 3.0))
    coarse = ndimage.gaussian_filter(rng.normal(0, 1, (coarse_n, coarse_n)), 1.5)
    coarse /= coarse.std() + 1e-9
    patches = ndimage.zoom(coarse, (rows / coarse_n, cols / coarse_n), order=1)[:rows, :cols]
    tint = np.stack([patches * 0.6, patches, patches * 0.3], axis=-1)
    img += tint * patch[surface][..., None]
    img += rng.normal(0, 1, (rows, cols, 1)).astype(np.float32) * fine[surface][..., None]
    # Road centre markings.
    if (surface == Surface.ROAD).any():
        for line in park.paths:
            if line.surface != Surface.ROAD:
                continue
            pts = resample_polyline(line.points, metres_per_px)
            dash = (np.arange(len(pts)) * metres_per_px) % 6.0 < 3.0
            c = np.clip((pts[dash, 0] / metres_per_px).astype(int), 0, cols - 1)
            r = np.clip(((park.size_m - pts[dash, 1]) / metres_per_px).astype(int), 0, rows - 1)
            img[r, c] = (0.9, 0.9, 0.85)
    return (np.clip(img, 0, 1) * 255).astype(np.uint8)


@dataclass
class SceneModel:
    model: mujoco.MjModel
    data: mujoco.MjData
    agent_mocap: list[int]  # mocap index of each park agent
    robot_mocap: int
    fpv_camera: int
    top_camera: int


def _rgba(rgb) -> str:
    return f"{rgb[0]:.3f} {rgb[1]:.3f} {rgb[2]:.3f} 1"


def _geom_xml(g, group: int) -> str:
    size = " ".join(f"{v:.4f}" for v in g.size)
    pos = " ".join(f"{v:.4f}" for v in g.pos)
    euler = " ".join(f"{v:.4f}" for v in g.euler)
    return (f'<geom type="{g.kind}" size="{size}" pos="{pos}" euler="{euler}" rgba="{_rgba(g.rgb)}" '
            f'group="{group}" contype="0" conaffinity="0"/>')


def build_scene(park: Park, fpv_fovy_deg: float = 70.0, offscreen: int = 2048) -> SceneModel:
    """Compile the park into a MuJoCo model whose textures and terrain are filled in."""
    W = park.size_m
    tex = ground_texture(park)
    th, tw = tex.shape[:2]
    flat = float(np.ptp(park.elevation)) < 1e-6
    ny, nx = park.elevation.shape
    top = max(float(park.elevation.max()), 1e-3)
    ground = (f'<geom name="ground" type="plane" size="{W / 2} {W / 2} 10" pos="{W / 2} {W / 2} 0" material="ground"/>'
              if flat else
              f'<geom name="ground" type="hfield" hfield="terrain" pos="{W / 2} {W / 2} 0" material="ground"/>')
    hfield = "" if flat else f'<hfield name="terrain" nrow="{ny}" ncol="{nx}" size="{W / 2} {W / 2} {top} 0.5"/>'
    bodies = []
    for o in park.objects:
        group = RECENT_GROUP if o.recent else 0
        geoms = "".join(_geom_xml(g, group) for g in o.geoms)
        bodies.append(f'<body pos="{o.x:.4f} {o.y:.4f} {o.z:.4f}" euler="0 0 {o.yaw:.5f}">{geoms}</body>')
    if park.works_area is not None:
        x0, y0, x1, y1 = park.works_area
        z = park.height_at((x0 + x1) / 2, (y0 + y1) / 2)
        bodies.append(f'<geom type="box" size="{(x1 - x0) / 2} {(y1 - y0) / 2} 0.2" pos="{(x0 + x1) / 2} {(y0 + y1) / 2} {z - 0.17}" '
                      f'rgba="{_rgba(SURFACE_LOOK[Surface.WORKS][0])}" group="{RECENT_GROUP}" contype="0" conaffinity="0"/>')
    for k, a in enumerate(park.agents):
        if a.kind == "pedestrian":
            body = (f'<geom type="capsule" size="0.22 0.55" pos="0 0 0.8" rgba="{_rgba(a.rgb)}" group="{AGENT_GROUP}" contype="0" conaffinity="0"/>'
                    f'<geom type="cylinder" size="0.2 0.2" pos="0 0 0.2" rgba="0.15 0.15 0.25 1" group="{AGENT_GROUP}" contype="0" conaffinity="0"/>'
                    f'<geom type="sphere" size="0.13" pos="0 0 1.58" rgba="0.85 0.68 0.55 1" group="{AGENT_GROUP}" contype="0" conaffinity="0"/>')
        else:
            body = (f'<geom type="box" size="{a.half_length} 0.9 0.45" pos="0 0 0.7" rgba="{_rgba(a.rgb)}" group="{AGENT_GROUP}" contype="0" conaffinity="0"/>'
                    f'<geom type="box" size="{a.half_length * 0.55} 0.85 0.35" pos="-0.3 0 1.45" rgba="0.5 0.65 0.75 1" group="{AGENT_GROUP}" contype="0" conaffinity="0"/>')
        bodies.append(f'<body name="agent{k}" mocap="true" pos="0 0 -50">{body}</body>')
    xml = f"""<mujoco model="park">
<compiler angle="radian"/>
<visual>
  <global offwidth="{offscreen}" offheight="{offscreen}" fovy="{fpv_fovy_deg}"/>
  <quality shadowsize="0" offsamples="0" numslices="10" numstacks="6"/>
  <map znear="0.0005" zfar="3" fogstart="0.45" fogend="1.6"/>
  <headlight ambient="0.42 0.42 0.42" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
  <rgba fog="0.78 0.84 0.9 1"/>
</visual>
<statistic extent="{W / 2}" center="{W / 2} {W / 2} 0"/>
<asset>
  <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.85 0.9 0.97" width="64" height="64"/>
  <texture name="ground" type="2d" builtin="flat" width="{tw}" height="{th}" rgb1="0 0 0"/>
  <material name="ground" texture="ground" texrepeat="1 1" texuniform="false" specular="0" shininess="0"/>
  {hfield}
</asset>
<worldbody>
  <light directional="true" pos="0 0 100" dir="0.3 0.2 -1" diffuse="0.5 0.5 0.5" specular="0 0 0" castshadow="false"/>
  {ground}
  {''.join(bodies)}
  <body name="robot" mocap="true" pos="0 0 -50">
    <camera name="fpv" pos="0 0 0" xyaxes="0 -1 0 0 0 1"/>
  </body>
  <camera name="top" pos="{W / 2} {W / 2} 200" projection="orthographic" fovy="10"/>
</worldbody>
</mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    adr = int(model.tex_adr[model.texture("ground").id])
    model.tex_data[adr:adr + tex.size] = tex.ravel()
    if not flat:
        model.hfield_data[:] = (park.elevation / top).ravel().astype(np.float32)
    fpv = model.camera("fpv").id
    model.cam_fovy[fpv] = fpv_fovy_deg
    data = mujoco.MjData(model)
    agent_mocap = [int(model.body_mocapid[model.body(f"agent{k}").id]) for k in range(len(park.agents))]
    robot = int(model.body_mocapid[model.body("robot").id])
    return SceneModel(model, data, agent_mocap, robot, fpv, model.camera("top").id)


def place_agents(scene: SceneModel, park: Park, t: float, poses: np.ndarray | None = None) -> None:
    """Move every pedestrian and vehicle mocap body to its pose at time t on its loop, or to `poses` [n, 3]
    (x, y, heading: where a simulation whose agents wait for the robot has them)."""
    for k, a in enumerate(park.agents):
        x, y, h = a.pose_at(t) if poses is None else (float(v) for v in poses[k])
        m = scene.agent_mocap[k]
        scene.data.mocap_pos[m] = (x, y, park.height_at(x, y))
        scene.data.mocap_quat[m] = (math.cos(h / 2), 0.0, 0.0, math.sin(h / 2))
