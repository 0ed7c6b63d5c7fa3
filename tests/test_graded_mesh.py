"""The graded skin mesh (MESHES["graded"]: headform.mesh side_rows and pole_grading).

22 divisions, 3 layers, 9 side rows, polar grading 0.22: 22^2 + 4 x 22 x 9 = 1276 quads per
surface, 3828 hexahedra. Chosen by running the drops of examples/mesh_convergence_study.py
(its 10 cases and the 500 mm drop tilted by 2, 5 and 10 deg) and eleven more (other heights,
the child at 35-45 deg and 300-500 mm) against 40 x 4; docs/mesh_convergence/graded.md has
the tables.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from headform.element import reference_quantities
from headform.mesh import build_skin_mesh, polar_grading, side_row_angles
from headform.params import MESHES, DropConditions, HeadformParams, InvalidParameterError, preset
from headform.solver import simulate_drop
from test_mesh import HEX_EDGES, INNER_R, OUTER_R, boundary_edges, corner_jacobians

GRADED = MESHES["graded"]
N = GRADED["mesh_divisions"]
ROWS = GRADED["mesh_side_rows"]
LAYERS = GRADED["mesh_layers"]
GRADING = GRADED["mesh_pole_grading"]


@pytest.fixture(scope="module")
def mesh():
    return build_skin_mesh(INNER_R, OUTER_R, 1, N, LAYERS, ROWS, GRADING)


def polar_deg(points: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(np.hypot(points[..., 0], points[..., 1]), -points[..., 2]))


def test_counts_and_the_rim(mesh) -> None:
    quads = N * N + 4 * N * ROWS
    assert mesh.quads.shape == (quads, 4)
    assert mesh.n_elements == quads * LAYERS == 3828
    assert len(boundary_edges(mesh.quads)) == 4 * N  # the rim keeps the uniform mesh's edges
    unit = mesh.nodes_m[: mesh.n_surface_nodes] / INNER_R
    rim = np.array(boundary_edges(mesh.quads)).ravel()
    assert np.abs(unit[rim, 2]).max() < 1e-12


def test_nodes_lie_on_the_layer_spheres_of_the_lower_hemisphere(mesh) -> None:
    r = np.linalg.norm(mesh.nodes_m, axis=1)
    ns = mesh.n_surface_nodes
    for layer, radius in enumerate(np.linspace(INNER_R, OUTER_R, LAYERS + 1)):
        np.testing.assert_allclose(r[layer * ns : (layer + 1) * ns], radius, rtol=1e-14)
    assert mesh.nodes_m[:, 2].max() < 1e-12
    key = np.round(mesh.nodes_m * 1e9).astype(np.int64)
    assert len(np.unique(key, axis=0)) == mesh.n_nodes


def test_elements_are_positive_and_stated_quality(mesh) -> None:
    """Measured: corner-Jacobian ratio min/max >= 0.794 everywhere (the default mesh: 0.716);
    edge aspect ratio 1.42 within 30 deg of the pole, 1.72 within 55 deg (every contact patch
    of the GTR 9 angles), 2.59 in the last side row at the rim (12 mm along the meridian,
    never in contact)."""
    p = mesh.nodes_m[mesh.outer_nodes][mesh.quads]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 3] - p[:, 0])
    assert (np.einsum("ij,ij->i", normal, p.mean(axis=1)) > 0.0).all()
    dets = corner_jacobians(mesh.nodes_m, mesh.hexes)
    assert (dets > 0.0).all()
    ratio = dets.min(axis=1) / dets.max(axis=1)
    x = mesh.nodes_m[mesh.hexes]
    edges = np.stack([np.linalg.norm(x[:, a] - x[:, b], axis=1) for a, b in HEX_EDGES], axis=1)
    aspect = edges.max(axis=1) / edges.min(axis=1)
    theta = polar_deg(x.mean(axis=1))
    assert ratio.min() > 0.78
    assert aspect[theta < 30.0].max() < 1.5
    assert aspect[theta < 55.0].max() < 1.8
    assert aspect.max() < 2.7


def test_volume_matches_the_shell_less_the_chord_deficit(mesh) -> None:
    """A bilinear face whose edges subtend theta_1, theta_2 on a sphere of radius R lies on
    average R (theta_1^2 + theta_2^2) / 12 inside it (a chord's mean gap below an arc is
    R theta^2 / 12), so the outer surface cuts A_o R_o <..> / 12 off the hemispherical shell
    and the inner one adds A_i R_i <..> / 12: net, the mesh lacks <theta_1^2 + theta_2^2> / 4
    of the shell's volume (<> the area-weighted mean over the quads, the same at every radius
    since the layers are radial copies). The next order is relative theta^2 / 12: 0.2 % at
    the largest faces here (0.15 rad, the graded rim's and the seed's 12 mm ones); 3 % leaves
    room for the faces' skew. The default mesh obeys the estimate to 0.1 % (0.550 % against
    0.550 %), the graded mesh too (0.330 % against 0.330 %)."""
    exact = 2.0 / 3.0 * math.pi * (OUTER_R**3 - INNER_R**3)
    for m in (mesh, build_skin_mesh(INNER_R, OUTER_R, 1, 14)):
        _, vol0, _ = reference_quantities(m.nodes_m, m.hexes)
        assert (vol0 > 0.0).all()
        q = m.nodes_m[m.quads] / INNER_R  # the inner surface, scaled to the unit sphere
        side = [np.linalg.norm(q[:, (k + 1) % 4] - q[:, k], axis=1) for k in range(4)]
        theta2 = 0.5 * (side[0] ** 2 + side[2] ** 2) + 0.5 * (side[1] ** 2 + side[3] ** 2)
        area = 0.5 * np.linalg.norm(np.cross(q[:, 2] - q[:, 0], q[:, 3] - q[:, 1]), axis=1)
        estimate = float((area * theta2).sum() / area.sum()) / 4.0
        assert (exact - vol0.sum()) / exact == pytest.approx(estimate, rel=0.03)


def test_grading_is_monotone_along_a_meridian(mesh) -> None:
    """Along the pole face's central line and on across the side face to the rim (y = 0,
    x >= 0), the node spacing grows monotonically from the pole to the rim; it is finer than
    the uniform mesh's pi / (2 n) on the pole face (the polar map's slope is below 1 for
    uniform-mesh angles below 52 deg, beyond the face's edge at 45) and the rim row is the
    coarsest."""
    outer = mesh.nodes_m[mesh.outer_nodes]
    line = outer[(np.abs(outer[:, 1]) < 1e-12) & (outer[:, 0] > -1e-12)]
    steps = np.diff(np.sort(polar_deg(line)))
    assert len(steps) == N // 2 + ROWS
    assert (np.diff(steps) > 0.0).all()
    uniform = 90.0 / N
    assert steps[: N // 2].max() < uniform
    assert steps[0] == pytest.approx((1.0 - GRADING) * uniform, rel=0.01)


def test_polar_map_and_side_rows() -> None:
    theta = np.linspace(0.0, 0.5 * np.pi, 1001)
    f = polar_grading(theta, 0.5)
    assert f[0] == 0.0 and f[-1] == pytest.approx(0.5 * np.pi, rel=1e-15)
    assert (np.diff(f) > 0.0).all() and (np.diff(f, 2) > 0.0).all()  # monotone, convex
    rows = side_row_angles(N, ROWS)
    assert rows[0] == pytest.approx(-0.25 * np.pi) and rows[-1] == pytest.approx(0.0, abs=1e-15)
    steps = np.diff(rows)
    assert steps[0] == pytest.approx(0.5 * np.pi / N, rel=1e-9)  # continuous across the edge
    np.testing.assert_allclose(steps[1:] / steps[:-1], steps[1] / steps[0], rtol=1e-9)


def test_the_default_arguments_build_the_uniform_meshes() -> None:
    uniform = build_skin_mesh(INNER_R, OUTER_R, 1, 14)
    explicit = build_skin_mesh(INNER_R, OUTER_R, 1, 14, None, 7, 0.0)
    np.testing.assert_array_equal(uniform.nodes_m, explicit.nodes_m)
    np.testing.assert_array_equal(uniform.hexes, explicit.hexes)
    p = preset("adult")
    assert (p.mesh_side_rows, p.mesh_pole_grading) == (0, 0.0)


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"mesh_divisions": 22, "mesh_side_rows": 12}, "mesh_side_rows"),
        ({"mesh_divisions": 0, "mesh_side_rows": 6}, "mesh_side_rows"),  # the seed's 10 / 2
        ({"mesh_side_rows": -1}, "mesh_side_rows"),
        ({"mesh_side_rows": 2.0}, "mesh_side_rows"),
        ({"mesh_pole_grading": 0.6}, "mesh_pole_grading"),
        ({"mesh_pole_grading": -0.1}, "mesh_pole_grading"),
        ({"mesh_pole_grading": math.nan}, "mesh_pole_grading"),
    ],
)
def test_bad_graded_mesh_parameters_are_named(changes: dict[str, object], name: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        HeadformParams(**changes).validate()
    assert info.value.name == name


@pytest.mark.parametrize(("side_rows", "grading"), [(0, 0.0), (12, 0.0), (5, 0.7)])
def test_bad_builder_arguments(side_rows: int, grading: float) -> None:
    with pytest.raises(ValueError, match="side rows|pole grading"):
        build_skin_mesh(INNER_R, OUTER_R, 1, 22, 3, side_rows, grading)


REFERENCE_40X4 = {
    ("adult", 0.376, 0.0): (249.55675452650962, 852.7700861289292),
    ("child", 0.376, 45.0): (272.18819418080244, 974.5308286129334),
}
"""Peak g and HIC36 on the 40 x 4 mesh (19,200 hexes, default skin of model version 3):
simulate_drop(preset(name, mesh_divisions=40, mesh_layers=4), DropConditions(drop_height_m=h,
impact_angle_deg=a)), about 15 s a drop, too slow for a test; the 376 mm value is
docs/mesh_convergence/study.json's (examples/mesh_convergence_study.py), the child's at 45 deg
from the same call (its patch reaches 60 deg off the pole, into the side rows: the check that
fails when they are too coarse). The graded mesh gives -0.6 % / -0.3 % and -1.4 % / -1.4 %;
with 5 side rows instead of 9 it gave -4.4 % / -6.2 % at 45 deg; the default mesh -0.8 % /
+0.2 % at 376 mm."""


@pytest.mark.parametrize(("case", "reference"), list(REFERENCE_40X4.items()))
def test_graded_mesh_is_within_2_percent_of_40x4(
    case: tuple[str, float, float], reference: tuple[float, float]
) -> None:
    name, height_m, angle_deg = case
    r = simulate_drop(
        preset(name, mesh="graded"),
        DropConditions(drop_height_m=height_m, impact_angle_deg=angle_deg),
    )
    assert r.n_elements == 3828
    assert r.peak_g == pytest.approx(reference[0], rel=0.02)
    assert r.hic36 == pytest.approx(reference[1], rel=0.02)
