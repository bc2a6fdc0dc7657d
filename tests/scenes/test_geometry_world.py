import numpy as np

from scenes.geometry_world import GeometryWorld
from scenes.spec import CameraSpec, random_scenario


def test_geometry_world_boxes_agree_with_the_rendered_world(world):
    """The same scenario and commands put the target's box where the rendered world's segmentation does."""
    geometry, cam = GeometryWorld(), CameraSpec()
    compared = 0
    for i in range(6):
        spec = random_scenario(np.random.default_rng(50 + i), hours=(8.0, 16.0), weathers=["clear"],
                               routes=["near", "medium", "far", "drive"], speed_levels=[3], decoy_prob=0.5, camera=cam,
                               aim_offset_frac=0.5)
        frames = geometry.initialize(spec), world.initialize(spec)
        assert frames[0].rgb.shape == frames[1].rgb.shape
        for action in (4, 0, 6, 2):  # zoom in, right, stay, up: the camera and the car move alike
            geometry.step(action), world.step(action)
            g, w = geometry.render().target, world.render().target
            assert (g is None) == (w is None) or min(g or w, key=lambda t: t.visible_fraction).visible_fraction < 0.1
            if g is not None and w is not None:
                assert abs(g.visible_fraction - w.visible_fraction) < 0.15
            if g is not None and w is not None and w.visible_fraction > 0.5:
                # cut by the frame edge, the hull's box and the silhouette's part (a roof is shorter than the hull)
                assert np.abs(np.subtract(g.box, w.box)).max() < 0.12 * (w.box[3] - w.box[1]) + 2.0, (spec.route, g.box, w.box)
                compared += 1
        assert geometry.ptz.state == world.ptz.state and abs(geometry.time_s - world.time_s) < 1e-9
    assert compared >= 10
