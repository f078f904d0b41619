"""Geometry of park objects: visual MuJoCo primitives in the object frame and 2-D collision footprints.

An object stands at (x, y) on the terrain with heading `yaw`; its visual geoms are in the object frame (z up from
the ground), its footprints are what blocks a ground robot (parts above robot height, such as a kiosk roof or a
tree canopy, have no footprint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

RGB = tuple[float, float, float]

WHITE: RGB = (0.92, 0.92, 0.9)
DARK: RGB = (0.12, 0.12, 0.13)
METAL: RGB = (0.55, 0.56, 0.58)
GLASS: RGB = (0.55, 0.7, 0.8)
WOOD: RGB = (0.45, 0.3, 0.15)
WATER: RGB = (0.2, 0.42, 0.65)


@dataclass(frozen=True)
class Geom:
    """A visual primitive; `size` follows MuJoCo (box: half extents; cylinder: radius, half height; ellipsoid: radii)."""

    kind: str
    pos: tuple[float, float, float]
    size: tuple[float, ...]
    rgb: RGB
    euler: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Footprint:
    """A 2-D collision primitive in the world frame: a circle (r) or an oriented box (hx, hy, yaw)."""

    shape: str
    x: float
    y: float
    r: float = 0.0
    hx: float = 0.0
    hy: float = 0.0
    yaw: float = 0.0

    def bounding_radius(self) -> float:
        return self.r if self.shape == "circle" else math.hypot(self.hx, self.hy)


@dataclass
class ObjectShape:
    geoms: list[Geom] = field(default_factory=list)
    # Footprints in the object frame, as (shape, x, y, r_or_hx, hy, yaw).
    local_footprints: list[tuple] = field(default_factory=list)

    def box(self, pos, half, rgb, euler=(0.0, 0.0, 0.0)) -> None:
        self.geoms.append(Geom("box", tuple(pos), tuple(half), rgb, tuple(euler)))

    def cyl(self, pos, r, half_h, rgb, euler=(0.0, 0.0, 0.0)) -> None:
        self.geoms.append(Geom("cylinder", tuple(pos), (r, half_h), rgb, tuple(euler)))

    def sphere(self, pos, r, rgb) -> None:
        self.geoms.append(Geom("sphere", tuple(pos), (r,), rgb))

    def ellipsoid(self, pos, radii, rgb) -> None:
        self.geoms.append(Geom("ellipsoid", tuple(pos), tuple(radii), rgb))

    def foot_circle(self, x, y, r) -> None:
        self.local_footprints.append(("circle", x, y, r, 0.0, 0.0))

    def foot_box(self, x, y, hx, hy, yaw=0.0) -> None:
        self.local_footprints.append(("box", x, y, hx, hy, yaw))


def world_footprints(shape: ObjectShape, x: float, y: float, yaw: float) -> list[Footprint]:
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for kind, lx, ly, a, b, lyaw in shape.local_footprints:
        wx, wy = x + c * lx - s * ly, y + s * lx + c * ly
        if kind == "circle":
            out.append(Footprint("circle", wx, wy, r=a))
        else:
            out.append(Footprint("box", wx, wy, hx=a, hy=b, yaw=yaw + lyaw))
    return out


# --- landmarks ---------------------------------------------------------------------------------------------------


def _red_road_post(o: ObjectShape, rgb: RGB, k: float, rng) -> None:
    # A row of three posts across the way, as in the paper's figure.
    for dy in (-1.1, 0.0, 1.1):
        o.cyl((0, dy, 0.45), 0.1, 0.45, rgb)
        o.cyl((0, dy, 0.65), 0.105, 0.06, WHITE)
        o.sphere((0, dy, 0.9), 0.1, rgb)
        o.foot_circle(0, dy, 0.1)


def _solar_panel(o, rgb, k, rng):
    w, d = 2.2 * k, 1.1 * k
    o.box((0, 0, 1.0 * k), (d / 2, w / 2, 0.03), rgb, (0.0, -0.55, 0.0))
    for dy in (-w / 2 + 0.1, w / 2 - 0.1):
        o.cyl((0, dy, 0.5 * k), 0.05, 0.5 * k, METAL)
    o.foot_box(0, 0, d / 2 * 0.85, w / 2)


def _gate(o, rgb, k, rng):
    half_open = 1.6
    for sy in (-1, 1):
        y = sy * (half_open + 0.2)
        o.box((0, y, 1.2), (0.2, 0.2, 1.2), rgb)
        o.foot_box(0, y, 0.2, 0.2)
        # Fence wings either side make the gate the way through.
        o.box((0, sy * (half_open + 0.4 + 2.5), 0.6), (0.04, 2.5, 0.6), rgb)
        o.foot_box(0, sy * (half_open + 0.4 + 2.5), 0.05, 2.5)
    o.box((0, 0, 2.55), (0.2, half_open + 0.4, 0.15), rgb)


def _fountain(o, rgb, k, rng):
    r = 2.6 * k
    o.cyl((0, 0, 0.3), r, 0.3, rgb)
    o.cyl((0, 0, 0.58), r - 0.25, 0.03, WATER)
    o.cyl((0, 0, 0.9), 0.25, 0.9, rgb)
    o.cyl((0, 0, 1.8), 0.9 * k, 0.08, rgb)
    o.sphere((0, 0, 2.05), 0.35, WATER)
    o.foot_circle(0, 0, r)


def _statue(o, rgb, k, rng):
    o.box((0, 0, 0.6), (0.6, 0.6, 0.6), (0.6, 0.6, 0.6))
    o.cyl((0, 0, 1.95), 0.3, 0.75, rgb)
    o.sphere((0, 0, 2.95), 0.28, rgb)
    o.cyl((0, 0.38, 2.2), 0.09, 0.45, rgb, (0.5, 0.0, 0.0))
    o.foot_box(0, 0, 0.6, 0.6)


def _kiosk(o, rgb, k, rng):
    o.box((0, 0, 1.2), (1.1, 1.1, 1.2), rgb)
    o.box((0, 0, 2.55), (1.45, 1.45, 0.15), WHITE)
    o.box((1.11, 0, 1.3), (0.02, 0.7, 0.4), DARK)
    o.foot_box(0, 0, 1.1, 1.1)


def _parked_car(o, rgb, k, rng):
    o.box((0, 0, 0.65), (2.1, 0.9, 0.4), rgb)
    o.box((-0.2, 0, 1.3), (1.1, 0.8, 0.3), rgb)
    o.box((0.93, 0, 1.3), (0.02, 0.72, 0.24), GLASS)
    for dx in (-1.35, 1.35):
        for dy in (-0.9, 0.9):
            o.cyl((dx, dy, 0.33), 0.33, 0.12, DARK, (math.pi / 2, 0.0, 0.0))
    o.foot_box(0, 0, 2.1, 0.95)


def _signpost(o, rgb, k, rng):
    o.cyl((0, 0, 1.2), 0.05, 1.2, METAL)
    o.box((0, 0, 2.0), (0.04, 0.6, 0.35), rgb)
    o.box((0.045, 0, 2.0), (0.005, 0.45, 0.05), WHITE)
    o.foot_circle(0, 0, 0.08)


def _phone_booth(o, rgb, k, rng):
    o.box((0, 0, 1.2), (0.5, 0.5, 1.2), rgb)
    o.box((0.51, 0, 1.2), (0.01, 0.35, 0.8), GLASS)
    o.box((0, 0, 2.45), (0.52, 0.52, 0.06), rgb)
    o.foot_box(0, 0, 0.5, 0.5)


def _picnic_table(o, rgb, k, rng):
    o.box((0, 0, 0.75), (1.0, 0.4, 0.03), rgb)
    for dy in (-0.7, 0.7):
        o.box((0, dy, 0.45), (1.0, 0.15, 0.03), rgb)
    for dx in (-0.8, 0.8):
        o.box((dx, 0, 0.37), (0.04, 0.75, 0.37), WOOD)
    o.foot_box(0, 0, 1.0, 0.9)


def _playground_slide(o, rgb, k, rng):
    o.box((-1.0, 0, 1.0), (0.4, 0.4, 0.04), METAL)
    for dx in (-1.35, -0.65):
        for dy in (-0.35, 0.35):
            o.cyl((dx, dy, 0.5), 0.04, 0.5, METAL)
    o.box((0.3, 0, 0.55), (1.1, 0.3, 0.03), rgb, (0.0, 0.7, 0.0))
    o.box((0.3, 0.3, 0.65), (1.1, 0.02, 0.1), rgb, (0.0, 0.7, 0.0))
    o.box((0.3, -0.3, 0.65), (1.1, 0.02, 0.1), rgb, (0.0, 0.7, 0.0))
    o.foot_box(-0.3, 0, 1.2, 0.45)


def _bus_shelter(o, rgb, k, rng):
    o.box((-0.7, 0, 1.1), (0.04, 1.6, 1.1), GLASS)
    o.box((0, 0, 2.25), (0.8, 1.75, 0.06), rgb)
    for dy in (-1.6, 1.6):
        o.box((-0.1, dy, 1.1), (0.6, 0.04, 1.1), rgb)
    o.box((-0.5, 0, 0.45), (0.15, 1.2, 0.04), rgb)
    o.foot_box(-0.1, 0, 0.65, 1.65)


def _water_tank(o, rgb, k, rng):
    o.cyl((0, 0, 1.8), 1.5, 1.3, rgb)
    o.cyl((0, 0, 3.15), 1.55, 0.05, DARK)
    for a in range(4):
        ang = a * math.pi / 2 + math.pi / 4
        o.cyl((1.2 * math.cos(ang), 1.2 * math.sin(ang), 0.25), 0.08, 0.25, METAL)
    o.foot_circle(0, 0, 1.5)


def _hay_bale(o, rgb, k, rng):
    for dx, dy in ((0.0, -0.9), (0.0, 0.9), (1.3, 0.0)):
        o.cyl((dx, dy, 0.75), 0.75, 0.6, rgb, (math.pi / 2, 0.0, 0.0))
        o.foot_box(dx, dy, 0.75, 0.6)


def _wooden_cabin(o, rgb, k, rng):
    hx, hy = 2.0 * k, 1.5 * k
    o.box((0, 0, 1.25), (hx, hy, 1.25), rgb)
    for sy in (-1, 1):
        o.box((0, sy * hy * 0.5, 2.75), (hx + 0.2, hy * 0.58, 0.06), DARK, (sy * 0.55, 0.0, 0.0))
    o.box((hx + 0.01, 0, 0.9), (0.02, 0.45, 0.9), DARK)
    o.foot_box(0, 0, hx, hy)


LANDMARK_BUILDERS = {
    "red_road_post": _red_road_post,
    "solar_panel": _solar_panel,
    "gate": _gate,
    "fountain": _fountain,
    "statue": _statue,
    "kiosk": _kiosk,
    "parked_car": _parked_car,
    "signpost": _signpost,
    "phone_booth": _phone_booth,
    "picnic_table": _picnic_table,
    "playground_slide": _playground_slide,
    "bus_shelter": _bus_shelter,
    "water_tank": _water_tank,
    "hay_bale": _hay_bale,
    "wooden_cabin": _wooden_cabin,
}


# --- props ---------------------------------------------------------------------------------------------------------


def _tree(o, rgb, k, rng):
    trunk_r = float(rng.uniform(0.15, 0.28)) * k
    canopy = float(rng.uniform(1.6, 2.8)) * k
    trunk_h = float(rng.uniform(1.8, 2.6)) * k
    o.cyl((0, 0, trunk_h / 2), trunk_r, trunk_h / 2, (0.35, 0.24, 0.14))
    o.ellipsoid((0, 0, trunk_h + canopy * 0.7), (canopy, canopy, canopy * 0.85), rgb)
    o.foot_circle(0, 0, trunk_r)


def _bench(o, rgb, k, rng):
    o.box((0, 0, 0.45), (0.8, 0.25, 0.03), rgb)
    o.box((0, -0.25, 0.75), (0.8, 0.03, 0.18), rgb)
    for dx in (-0.7, 0.7):
        o.box((dx, 0, 0.22), (0.04, 0.22, 0.22), DARK)
    o.foot_box(0, 0, 0.8, 0.28)


def _light_pole(o, rgb, k, rng):
    o.cyl((0, 0, 2.25), 0.07, 2.25, rgb)
    o.box((0.25, 0, 4.45), (0.3, 0.12, 0.06), rgb)
    o.foot_circle(0, 0, 0.09)


def _trash_can(o, rgb, k, rng):
    o.cyl((0, 0, 0.45), 0.28, 0.45, rgb)
    o.cyl((0, 0, 0.92), 0.3, 0.03, DARK)
    o.foot_circle(0, 0, 0.3)


def _bollard(o, rgb, k, rng):
    o.cyl((0, 0, 0.4), 0.1, 0.4, rgb)
    o.foot_circle(0, 0, 0.1)


def _bush(o, rgb, k, rng):
    r = float(rng.uniform(0.6, 1.4)) * k
    o.ellipsoid((0, 0, r * 0.6), (r, r * float(rng.uniform(0.8, 1.1)), r * 0.7), rgb)
    o.foot_circle(0, 0, r * 0.9)


def _rock(o, rgb, k, rng):
    r = float(rng.uniform(0.4, 1.2)) * k
    o.ellipsoid((0, 0, r * 0.3), (r, r * float(rng.uniform(0.6, 1.0)), r * 0.55), rgb)
    o.foot_circle(0, 0, r * 0.9)


def _fence(o, rgb, k, rng):
    # A fence panel of length 2k metres along the object's x axis.
    o.box((0, 0, 0.55), (k, 0.03, 0.55), rgb)
    o.foot_box(0, 0, k, 0.05)


def _hedge(o, rgb, k, rng):
    # A boundary hedge segment 2k metres long and 1 m deep, buried 0.8 m so it follows sloping ground.
    o.box((0, 0, 0.2), (k, 0.5, 1.0), rgb)
    o.foot_box(0, 0, k, 0.5)


def _barrier(o, rgb, k, rng):
    o.box((0, 0, 0.5), (1.0, 0.15, 0.5), rgb)
    o.box((0, 0, 0.75), (1.01, 0.16, 0.08), WHITE)
    o.foot_box(0, 0, 1.0, 0.15)


def _container(o, rgb, k, rng):
    o.box((0, 0, 1.3), (3.0, 1.2, 1.3), rgb)
    o.foot_box(0, 0, 3.0, 1.2)


PROP_BUILDERS = {
    "tree": _tree,
    "bench": _bench,
    "light_pole": _light_pole,
    "trash_can": _trash_can,
    "bollard": _bollard,
    "bush": _bush,
    "rock": _rock,
    "fence": _fence,
    "hedge": _hedge,
    "barrier": _barrier,
    "container": _container,
}


def build_shape(type_: str, rgb: RGB, scale: float, rng: np.random.Generator) -> ObjectShape:
    """The visual geoms and local footprints of an object of catalogue type `type_`."""
    builder = LANDMARK_BUILDERS.get(type_) or PROP_BUILDERS.get(type_)
    if builder is None:
        raise KeyError(f"unknown object type {type_!r}")
    shape = ObjectShape()
    builder(shape, rgb, scale, rng)
    return shape
