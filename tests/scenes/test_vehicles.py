"""Vehicle and decoy meshes: valid, outward-facing, inside their extent, decoys without car parts."""

import numpy as np
import pytest

from scenes.spec import DECOY_TYPES, VEHICLE_TYPES
from scenes.vehicles import MODEL_BUILDERS, ROLES, build_model

TOL = 1e-3  # metres a vertex may stray past the model's extent (float32 rounding)


@pytest.fixture(scope="module", params=list(MODEL_BUILDERS))
def model(request):
    return build_model(request.param)


def test_every_scenario_type_has_a_builder():
    assert set(VEHICLE_TYPES) | set(DECOY_TYPES) == set(MODEL_BUILDERS)
    with pytest.raises(ValueError):
        build_model("hovercraft")


def test_meshes_are_valid_arrays(model):
    meshes = model.meshes()
    assert meshes and set(meshes) <= set(ROLES)
    for role, (v, n, uv, t) in meshes.items():
        assert v.dtype == n.dtype == uv.dtype == np.float32 and t.dtype == np.uint32, role
        assert v.shape == n.shape and v.ndim == 2 and v.shape[1] == 3 and uv.shape == (len(v), 2), role
        assert t.ndim == 2 and t.shape[1] == 3 and len(t) > 0, role
        assert t.max() < len(v), role
        assert np.isfinite(v).all() and np.isfinite(n).all() and np.isfinite(uv).all(), role
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-4, err_msg=role)


def test_triangles_wind_counter_clockwise_seen_from_outside(model):
    """SAPIEN culls back faces: each triangle's winding must agree with its normals."""
    for role, (v, n, _, t) in model.meshes().items():
        a, b, c = (v[t[:, k]].astype(float) for k in range(3))
        cross = np.cross(b - a, c - a)
        assert (np.linalg.norm(cross, axis=1) > 0).all(), f"{role}: degenerate triangles"
        facing = (cross * n[t].astype(float).sum(1)).sum(1)
        assert (facing > 0).all(), f"{role}: {(facing <= 0).sum()} triangles wound against their normals"


def test_every_piece_is_a_closed_outward_solid(model):
    """Positive enclosed volume: the normals point out of each piece, not into it."""
    for role, (v, _, t) in model.pieces:
        a, b, c = (v[t[:, k]] for k in range(3))
        volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6
        assert volume > 0, f"{role} piece of {model.name} is inside out (volume {volume})"


def test_model_fills_its_extent(model):
    """Ground-truth boxes come from length/width/height: the mesh must lie inside and reach it."""
    v = np.concatenate([m[0] for m in model.meshes().values()])
    half = np.array([model.length / 2, model.width / 2])
    assert (np.abs(v[:, :2]) <= half + TOL).all(), (np.abs(v[:, :2]).max(0), half)
    assert v[:, 2].min() >= -TOL and v[:, 2].max() <= model.height + TOL
    assert v[:, 2].min() <= 0.01 and v[:, 2].max() >= model.height - 0.01
    assert np.abs(v[:, 0]).max() >= half[0] - 0.02 and np.abs(v[:, 1]).max() >= half[1] - 0.02


def test_triangle_budget(model):
    assert model.triangle_count() <= 4000


def test_legacy_parts_are_boxes_with_known_roles(model):
    parts = model.parts
    assert len(parts) == len(model.pieces)
    assert all(p.shape == "box" and p.role in ROLES and min(p.size) >= 0 for p in parts)


@pytest.mark.parametrize("name", VEHICLE_TYPES)
def test_vehicles_have_car_parts_and_headlights_ahead(name):
    m = build_model(name)
    assert not m.is_decoy
    assert {"body", "glass", "tire", "rim", "head", "tail"} <= set(m.meshes())
    assert len(m.headlights) == 2
    for x, y, z in m.headlights:
        assert x > m.length / 2 and abs(y) < m.width / 2 and 0 < z < m.height


@pytest.mark.parametrize("name", DECOY_TYPES)
def test_decoys_have_no_wheels_windows_or_lights(name):
    m = build_model(name)
    assert m.is_decoy and not m.headlights
    assert not {"tire", "rim", "glass", "head", "tail"} & set(m.meshes())


def test_block_is_painted_body_with_nothing_standing_proud():
    m = build_model("block")
    meshes = m.meshes()
    assert set(meshes) == {"body", "print_dark"}  # windows and wheels are paint, not parts
    body_y = np.abs(meshes["body"][0][:, 1]).max()
    assert np.abs(meshes["print_dark"][0][:, 1]).max() <= body_y + 0.005
    # painted on both sides: the camera sees one or the other
    assert meshes["print_dark"][0][:, 1].min() < 0 < meshes["print_dark"][0][:, 1].max()


def test_cutout_is_a_thin_board_cut_to_its_print():
    m = build_model("cutout")
    meshes = m.meshes()
    y = np.concatenate([mesh[0][:, 1] for mesh in meshes.values()])
    assert m.width <= 0.1 and y.max() - y.min() <= 0.1
    boards = [v for role, (v, _, _) in m.pieces if role == "board"]
    face = max(v[:, 1].max() for v in boards if v[:, 1].min() < -0.02)  # the backing board's printed face
    backing = [v for v in boards if v[:, 1].max() <= face + 1e-4]
    hubcaps = [v for v in boards if v[:, 1].max() > face + 1e-4]
    assert len(hubcaps) == 2
    for role, (v, _, _) in m.pieces:  # the print lies on the +y face only
        if role in ("body", "print_dark") or any(v is h for h in hubcaps):
            assert v[:, 1].min() >= face - 1e-4, role
    assert meshes["stake"][0][:, 1].max() <= min(v[:, 1].min() for v in backing) + 0.03  # stakes behind the board
    # the board hugs the print (no light frame round it that would give it away from afar)
    board_x = np.concatenate([v[:, 0] for v in backing])
    print_x = meshes["body"][0][:, 0]
    assert board_x.max() - print_x.max() < 0.05 and print_x.min() - board_x.min() < 0.05
    assert meshes["print_dark"][0][:, 2].min() < 0.1  # the printed tyres stand on the road
