"""The sky as an environment map: the backdrop of image-based lighting.

SAPIEN's minimal shader always adds diffuse and specular image-based light
from the scene's environment map (a cubemap), so a sky cubemap costs nothing
per frame: it gives vertical surfaces blue skylight from above and darker
light from the ground, and car paint and glass a reflection of the sky. The
visible sky itself is still painted by :func:`scenes.atmosphere.composite_weather`.

Cubemap axes follow SAPIEN's lookup (``texcoord.xzy``): the cube's +y is the
world's up. The sky depends on elevation only, so the four side faces are the
same image, top rows up.
"""

from __future__ import annotations

import math

import numpy as np

from .atmosphere import Lighting

__all__ = ["sky_faces", "SKY_FACE_ORDER"]

#: the order :class:`sapien.render.RenderCubemap` takes its six faces in
SKY_FACE_ORDER = ("px", "nx", "py", "ny", "pz", "nz")


def _sky_color(light: Lighting, elevation: np.ndarray) -> np.ndarray:
    """sRGB 0-1 colour of the sky (and the ground below the horizon) for elevations in radians."""
    t = np.clip(elevation / math.radians(35.0), 0.0, 1.0)[..., None]
    sky = light.sky_horizon * (1 - t) + light.sky_zenith * t
    # below the horizon: the ground, lit like the world's ground, darker than the horizon
    ground = light.sky_horizon * 0.3 + np.array([0.03, 0.035, 0.02])
    below = np.clip(-elevation / math.radians(10.0), 0.0, 1.0)[..., None]
    return np.where(elevation[..., None] >= 0, sky, light.sky_horizon * (1 - below) + ground * below)


def sky_faces(light: Lighting, size: int = 32) -> dict[str, np.ndarray]:
    """Six sRGB uint8 (size, size, 3) cubemap faces of the sky for one lighting.

    :param size: pixels per face edge; diffuse image-based light reads a blurred level,
        so a small map is enough.
    """
    c = (np.arange(size) + 0.5) / size * 2 - 1
    u, v = np.meshgrid(c, c)  # v grows down the image
    side = _sky_color(light, np.arctan2(-v, np.sqrt(1 + u**2)))
    up = _sky_color(light, np.arctan2(1.0, np.sqrt(u**2 + v**2)))
    down = _sky_color(light, -np.arctan2(1.0, np.sqrt(u**2 + v**2)))
    to8 = lambda img: (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)  # noqa: E731
    side8 = to8(side)
    return {"px": side8, "nx": side8, "py": to8(up), "ny": to8(down), "pz": side8, "nz": side8}
