"""strapdown.viz.assets: the body meshes the project makes and ships in assets/."""

from __future__ import annotations

import numpy as np
import pytest

from strapdown.viz import assets


@pytest.mark.parametrize("name", assets.MESH_NAMES)
def test_shipped_file_matches_the_generator_byte_for_byte(name):
    shipped = assets.asset_path(name)
    assert shipped.exists(), f"{shipped} missing: run python -m strapdown.viz.assets"
    assert shipped.read_bytes() == assets.to_glb(assets.build_mesh(name))


@pytest.mark.parametrize("name", assets.MESH_NAMES)
def test_shipped_files_are_small(name):
    assert assets.asset_path(name).stat().st_size < 100_000


@pytest.mark.parametrize("name", assets.MESH_NAMES)
def test_load_mesh_returns_typed_arrays(name):
    m = assets.load_mesh(name)
    assert m.vertices.dtype == np.float32 and m.vertices.shape[1] == 3
    assert m.faces.dtype == np.int32 and m.faces.shape[1] == 3
    assert m.vertex_colors.dtype == np.uint8 and m.vertex_colors.shape == (len(m.vertices), 4)
    assert m.faces.min() == 0 and m.faces.max() == len(m.vertices) - 1


@pytest.mark.parametrize("name", assets.MESH_NAMES)
def test_load_mesh_equals_build_mesh(name):
    a, b = assets.load_mesh(name), assets.build_mesh(name)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.vertex_colors, b.vertex_colors)


@pytest.mark.parametrize("name", assets.MESH_NAMES)
def test_faces_wind_outwards(name):
    """Positive enclosed volume (divergence theorem) means counter-clockwise outward faces."""
    m = assets.build_mesh(name)
    tri = m.vertices.astype(float)[m.faces]
    volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0
    assert volume > 0


def test_sensor_box_is_imu_sized_with_x_longest():
    ext = np.ptp(assets.build_mesh("sensor_box").vertices, axis=0)
    np.testing.assert_allclose(ext, [0.061, 0.041, 0.021], atol=1e-6)  # shell + 0.5 mm markers


def test_head_has_its_nose_on_plus_x():
    v = assets.build_mesh("head").vertices
    assert v[:, 0].max() > 0.12 and -v[:, 0].min() < 0.1  # nose forward, flat back
    np.testing.assert_allclose(v[:, 1].max(), -v[:, 1].min(), atol=1e-6)  # left-right symmetric


def test_glb_is_valid_gltf_for_third_party_readers():
    """trimesh reads our GLB with glTF's y-up axes: body z (up) is glTF y."""
    import trimesh  # a declared dependency
    m = assets.build_mesh("head")
    tm = trimesh.load(assets.asset_path("head"), process=False, force="mesh")
    assert tm.vertices.shape == m.vertices.shape
    np.testing.assert_allclose(tm.vertices[:, 1], m.vertices[:, 2], atol=1e-7)


def test_unknown_mesh_name_is_refused():
    with pytest.raises(ValueError, match="unknown mesh"):
        assets.load_mesh("teapot")


def test_load_mesh_falls_back_to_the_generator_without_files(tmp_path):
    m = assets.load_mesh("sensor_box", directory=tmp_path)
    assert len(m.vertices) == len(assets.build_mesh("sensor_box").vertices)


def test_vertex_normals_are_unit_and_outward_on_the_box():
    m = assets.build_mesh("sensor_box")
    n = assets.vertex_normals(m)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)
    shell = slice(0, 24)  # the grey housing: 6 faces × 4 vertices, centred on the origin
    assert np.all(np.einsum("ij,ij->i", n[shell], m.vertices[shell]) > 0)
