"""Vehicle and decoy models built in code from primitive parts.

Each model is a list of :class:`Part` in the vehicle's frame (x forward,
y left, z up, origin on the ground under the centre). A part's ``role``
says how it is coloured: ``body`` takes the scenario's colour, ``head``
and ``tail`` glow at night, the rest have fixed materials.

Seven vehicle types (sedan, SUV, pickup, van, bus, truck, sports car) have
wheels, windows and lights. Two decoys pass for a vehicle from far away but
not up close: ``cutout`` is a flat printed car side on a framed board with
stakes, ``block`` is a car-sized painted shape with no wheels or windows.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = ["Part", "Model", "build_model", "MODEL_BUILDERS"]

Role = Literal["body", "glass", "tire", "rim", "head", "tail", "trim", "board", "stake", "print_dark"]


@dataclass(frozen=True)
class Part:
    shape: Literal["box", "cylinder"]
    size: tuple[float, ...]  # box: half sizes (x, y, z); cylinder: (radius, half_length) along y
    pos: tuple[float, float, float]
    role: Role


@dataclass
class Model:
    name: str
    parts: list[Part] = field(default_factory=list)
    length: float = 4.5
    width: float = 1.8
    height: float = 1.5
    headlights: list[tuple[float, float, float]] = field(default_factory=list)
    is_decoy: bool = False

    def box(self, hx, hy, hz, x, y, z, role: Role = "body") -> None:
        self.parts.append(Part("box", (hx, hy, hz), (x, y, z), role))

    def wheel(self, x: float, y: float, r: float, half_w: float = 0.13) -> None:
        self.parts.append(Part("cylinder", (r, half_w), (x, y, r), "tire"))
        side = 1 if y > 0 else -1
        self.parts.append(Part("cylinder", (r * 0.55, 0.02), (x, y + side * (half_w + 0.01), r), "rim"))


def _car_like(name, L, W, body_h, clear, cab_len, cab_h, cab_shift, wheel_r, glass_inset=0.04) -> Model:
    """A body slab, a cabin with windows all round, four wheels and lights."""
    m = Model(name, length=L, width=W, height=clear + body_h + cab_h)
    z_body = clear + body_h / 2
    m.box(L / 2, W / 2, body_h / 2, 0, 0, z_body)
    z_cab = clear + body_h + cab_h / 2
    m.box(cab_len / 2, W / 2 - 0.08, cab_h / 2, cab_shift, 0, z_cab)
    # windows: side strips, windscreen and rear screen, slightly proud of the cabin
    m.box(cab_len / 2 - 0.15, W / 2 - 0.08 + glass_inset, cab_h * 0.33, cab_shift, 0, z_cab + 0.02, "glass")
    m.box(0.03, W / 2 - 0.2, cab_h * 0.35, cab_shift + cab_len / 2 + 0.01, 0, z_cab + 0.02, "glass")
    m.box(0.03, W / 2 - 0.2, cab_h * 0.33, cab_shift - cab_len / 2 - 0.01, 0, z_cab + 0.02, "glass")
    wx = L / 2 - wheel_r - 0.35
    for x in (wx, -wx):
        for y in (W / 2 - 0.1, -(W / 2 - 0.1)):
            m.wheel(x, y, wheel_r)
    _lights(m, L, W, clear + body_h * 0.65)
    m.box(L / 2 + 0.02, W / 2 - 0.05, 0.06, 0, 0, clear + 0.08, "trim")  # bumper line
    return m


def _lights(m: Model, L: float, W: float, z: float) -> None:
    for y in (W / 2 - 0.3, -(W / 2 - 0.3)):
        m.box(0.03, 0.18, 0.07, L / 2 + 0.02, y, z, "head")
        m.box(0.03, 0.16, 0.07, -L / 2 - 0.02, y, z, "tail")
        m.headlights.append((L / 2 + 0.1, y, z))


def sedan() -> Model:
    return _car_like("sedan", 4.6, 1.8, 0.7, 0.3, 2.3, 0.6, -0.2, 0.33)


def suv() -> Model:
    return _car_like("suv", 4.8, 1.95, 0.85, 0.45, 3.0, 0.8, -0.5, 0.4)


def sports() -> Model:
    return _car_like("sports", 4.4, 1.9, 0.5, 0.15, 1.9, 0.42, -0.35, 0.32)


def pickup() -> Model:
    L, W, clear, body_h = 5.4, 1.95, 0.45, 0.8
    m = Model("pickup", length=L, width=W, height=2.0)
    m.box(L / 2, W / 2, body_h / 2, 0, 0, clear + body_h / 2)
    z_cab = clear + body_h + 0.4
    m.box(0.9, W / 2 - 0.05, 0.4, 1.1, 0, z_cab)
    m.box(0.75, W / 2, 0.25, 1.1, 0, z_cab + 0.05, "glass")
    m.box(0.03, W / 2 - 0.2, 0.27, 2.01, 0, z_cab + 0.05, "glass")
    # open bed: side walls, tailgate, dark floor
    bed_x, bed_len = -1.2, 2.4
    for y in (W / 2 - 0.05, -(W / 2 - 0.05)):
        m.box(bed_len / 2, 0.05, 0.25, bed_x, y, clear + body_h + 0.25)
    m.box(0.05, W / 2, 0.25, bed_x - bed_len / 2, 0, clear + body_h + 0.25)
    m.box(bed_len / 2, W / 2 - 0.1, 0.02, bed_x, 0, clear + body_h + 0.02, "print_dark")
    for x in (1.7, -1.6):
        for y in (W / 2 - 0.1, -(W / 2 - 0.1)):
            m.wheel(x, y, 0.42)
    _lights(m, L, W, clear + body_h * 0.7)
    return m


def van() -> Model:
    L, W, H, clear = 5.0, 2.0, 2.3, 0.35
    m = Model("van", length=L, width=W, height=H)
    m.box(L / 2 - 0.4, W / 2, (H - clear) / 2, -0.4, 0, clear + (H - clear) / 2)
    m.box(0.4, W / 2, (H - clear) * 0.3, L / 2 - 0.4, 0, clear + (H - clear) * 0.3)  # bonnet
    m.box(0.03, W / 2 - 0.15, 0.35, L / 2 - 0.79, 0, H - 0.55, "glass")  # windscreen
    for y in (W / 2 + 0.01, -(W / 2 + 0.01)):
        m.box(0.35, 0.02, 0.3, L / 2 - 1.2, y, H - 0.6, "glass")  # driver windows
        m.box(1.0, 0.02, 0.28, -0.6, y, H - 0.6, "glass")  # rear side windows
    for x in (1.5, -1.6):
        for y in (W / 2 - 0.1, -(W / 2 - 0.1)):
            m.wheel(x, y, 0.36)
    _lights(m, L, W, clear + 0.45)
    return m


def bus() -> Model:
    L, W, H, clear = 11.0, 2.5, 3.1, 0.35
    m = Model("bus", length=L, width=W, height=H)
    m.box(L / 2, W / 2, (H - clear) / 2, 0, 0, clear + (H - clear) / 2)
    for y in (W / 2 + 0.01, -(W / 2 + 0.01)):
        m.box(L / 2 - 0.8, 0.02, 0.45, -0.2, y, H - 0.9, "glass")  # long window strip
        m.box(L / 2 - 0.3, 0.02, 0.05, 0, y, 1.0, "trim")  # stripe
    m.box(0.03, W / 2 - 0.1, 0.6, L / 2 + 0.01, 0, H - 1.0, "glass")
    for x in (L / 2 - 2.0, -(L / 2 - 2.5)):
        for y in (W / 2 - 0.1, -(W / 2 - 0.1)):
            m.wheel(x, y, 0.5, 0.16)
    _lights(m, L, W, 0.75)
    return m


def truck() -> Model:
    L, W, clear = 8.5, 2.45, 0.5
    m = Model("truck", length=L, width=W, height=3.6)
    cab_x = L / 2 - 1.1
    m.box(1.1, W / 2, 1.15, cab_x, 0, clear + 1.15)
    m.box(0.03, W / 2 - 0.15, 0.4, L / 2 + 0.01, 0, clear + 1.7, "glass")
    for y in (W / 2 + 0.01, -(W / 2 + 0.01)):
        m.box(0.45, 0.02, 0.35, cab_x + 0.3, y, clear + 1.65, "glass")
    box_len = L - 2.4
    m.box(box_len / 2, W / 2 + 0.02, 1.45, -L / 2 + box_len / 2, 0, clear + 0.2 + 1.45, "trim")  # cargo box
    m.box(box_len / 2, W / 2 - 0.1, 0.1, -L / 2 + box_len / 2, 0, clear + 0.1, "print_dark")  # chassis
    for x in (cab_x, -L / 2 + 1.2, -L / 2 + 2.4):
        for y in (W / 2 - 0.15, -(W / 2 - 0.15)):
            m.wheel(x, y, 0.52, 0.17)
    _lights(m, L, W, clear + 0.4)
    return m


def cutout() -> Model:
    """A printed car side on a thin framed board, held up by two stakes.

    The board is thin along the model's y axis and its print is on the +y
    face, which faces the camera mast when the model stands on a road (see
    :mod:`scenes.world`). From afar it is a car-coloured shape with dark
    wheels; up close it is flat, framed by a light board and has stakes.
    """
    m = Model("cutout", length=5.2, width=0.1, height=1.9, is_decoy=True)
    m.box(2.6, 0.015, 0.95, 0, 0, 0.3 + 0.95, "board")
    m.box(2.3, 0.02, 0.35, 0, 0.02, 0.65 + 0.35, "body")  # printed body
    m.box(1.15, 0.02, 0.3, -0.2, 0.02, 1.35 + 0.3, "body")  # printed cabin
    m.box(0.95, 0.021, 0.17, -0.2, 0.025, 1.35 + 0.3, "print_dark")  # printed windows
    for x in (1.45, -1.45):
        m.box(0.33, 0.021, 0.33, x, 0.025, 0.33 + 0.3, "print_dark")  # printed wheels
    for x in (1.9, -1.9):
        m.box(0.04, 0.04, 0.65, x, -0.04, 0.65, "stake")
    return m


def block() -> Model:
    """A car-sized painted shape with no wheels, windows or lights."""
    m = Model("block", length=4.5, width=1.8, height=1.45, is_decoy=True)
    m.box(2.25, 0.9, 0.45, 0, 0, 0.45)
    m.box(1.3, 0.82, 0.3, -0.2, 0, 1.15)
    return m


MODEL_BUILDERS = {
    "sedan": sedan,
    "suv": suv,
    "pickup": pickup,
    "van": van,
    "bus": bus,
    "truck": truck,
    "sports": sports,
    "cutout": cutout,
    "block": block,
}


def build_model(name: str) -> Model:
    """The parts of a named vehicle or decoy model."""
    try:
        return MODEL_BUILDERS[name]()
    except KeyError:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(MODEL_BUILDERS)}") from None
