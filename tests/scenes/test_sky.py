import numpy as np

from scenes.atmosphere import lighting_for
from scenes.sky import SKY_FACE_ORDER, sky_faces
from scenes.spec import WeatherSpec


def test_sky_faces_are_a_sky_above_a_ground():
    faces = sky_faces(lighting_for(12.0, WeatherSpec()), size=16)
    assert tuple(faces) == SKY_FACE_ORDER
    side = faces["px"].astype(float)
    assert side.shape == (16, 16, 3) and faces["px"].dtype == np.uint8
    # top rows are sky (blue dominates by day), bottom rows the darker ground
    assert side[0, :, 2].mean() > side[0, :, 0].mean()
    assert side[-1].mean() < side[0].mean()
    assert faces["ny"].mean() < faces["py"].mean()


def test_night_sky_is_darker_than_noon():
    noon = sky_faces(lighting_for(12.0, WeatherSpec()), size=8)
    night = sky_faces(lighting_for(23.0, WeatherSpec()), size=8)
    assert night["py"].mean() < 0.3 * noon["py"].mean()
