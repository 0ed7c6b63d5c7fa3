"""Tests of the cube-sphere hexahedral skin mesh (headform.mesh).

Counts: with n = 10 L divisions per cube face the lower hemisphere has n^2 + 4 n (n / 2) = 3 n^2
quads and 3 n^2 + 2 n + 1 nodes per surface (the bottom face's (n + 1)^2 nodes, plus each side
face's n (n / 2) new ones less the n / 2 nodes of each vertical cube edge shared by two sides),
4 n edges on the rim, 2 L element layers: 600 L^3 hexes, (2 L + 1)(3 n^2 + 2 n + 1) nodes.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from headform.element import NATURAL_COORDS, reference_quantities, shape_gradients_natural
from headform.mesh import build_skin_mesh

INNER_R = 0.0685
OUTER_R = 0.0825
HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
             (0, 4), (1, 5), (2, 6), (3, 7)]  # fmt: skip


def corner_jacobians(nodes: np.ndarray, hexes: np.ndarray) -> np.ndarray:
    """(n_elements, 8) Jacobian determinants of the trilinear map at the eight corners."""
    x = nodes[hexes]
    dets = [
        np.linalg.det(np.einsum("eai,aj->eij", x, shape_gradients_natural(*corner)))
        for corner in NATURAL_COORDS
    ]
    return np.stack(dets, axis=1)


def boundary_edges(quads: np.ndarray) -> list[tuple[int, int]]:
    count = Counter()
    for q in quads:
        for k in range(4):
            count[tuple(sorted((int(q[k]), int(q[(k + 1) % 4]))))] += 1
    assert set(count.values()) <= {1, 2}  # a manifold surface
    return [e for e, c in count.items() if c == 1]


@pytest.mark.parametrize(
    ("level", "elements", "nodes", "quads", "surface_nodes", "rim_edges"),
    [(1, 600, 963, 300, 321, 40), (2, 4800, 6205, 1200, 1241, 80)],
)
def test_counts(
    level: int, elements: int, nodes: int, quads: int, surface_nodes: int, rim_edges: int
) -> None:
    mesh = build_skin_mesh(INNER_R, OUTER_R, level)
    assert mesh.n_elements == elements
    assert mesh.n_nodes == nodes
    assert mesh.quads.shape == (quads, 4)
    assert mesh.n_surface_nodes == surface_nodes
    assert mesh.n_layers == 2 * level
    rim = boundary_edges(mesh.quads)
    assert len(rim) == rim_edges
    unit = mesh.nodes_m[: mesh.n_surface_nodes] / INNER_R
    assert np.abs(unit[np.array(rim).ravel(), 2]).max() < 1e-12  # the rim lies on the equator
    assert len(np.unique(mesh.hexes)) == nodes  # every node is used


def test_layers_radii_and_hemisphere() -> None:
    mesh = build_skin_mesh(INNER_R, OUTER_R, 1)
    r = np.linalg.norm(mesh.nodes_m, axis=1)
    ns = mesh.n_surface_nodes
    for layer, radius in enumerate(np.linspace(INNER_R, OUTER_R, mesh.n_layers + 1)):
        np.testing.assert_allclose(r[layer * ns : (layer + 1) * ns], radius, rtol=1e-14)
    np.testing.assert_allclose(r[mesh.inner_nodes], INNER_R, rtol=1e-14)
    np.testing.assert_allclose(r[mesh.outer_nodes], OUTER_R, rtol=1e-14)
    assert mesh.nodes_m[:, 2].max() < 1e-12  # the impact-side (lower) hemisphere
    # node layers are radial copies of one another
    np.testing.assert_allclose(
        mesh.nodes_m[mesh.outer_nodes] / OUTER_R, mesh.nodes_m[mesh.inner_nodes] / INNER_R,
        atol=1e-14,
    )  # fmt: skip
    # no duplicate nodes
    key = np.round(mesh.nodes_m * 1e9).astype(np.int64)
    assert np.unique(key, axis=0).shape[0] == mesh.n_nodes


def test_quads_face_outwards_and_hexes_are_positive() -> None:
    mesh = build_skin_mesh(INNER_R, OUTER_R, 1)
    p = mesh.nodes_m[mesh.quads]
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 3] - p[:, 0])
    assert (np.einsum("ij,ij->i", normal, p.mean(axis=1)) > 0.0).all()
    assert (corner_jacobians(mesh.nodes_m, mesh.hexes) > 0.0).all()


def test_element_quality_default_mesh() -> None:
    """No degenerate or badly shaped element, at the pole or anywhere else.

    Measured at level 1: corner-Jacobian ratio min/max >= 0.68 everywhere (0.82 at the pole,
    where only the radial taper r_inner^2 / r_outer^2 distorts the elements), edge aspect ratio
    <= 1.85, outer quad corner angles 65..120 degrees (120 at the cube's corners), outer edges
    9.2..12.9 mm (the seed's "about 12 mm"). Bounds carry a margin of a few per cent.
    """
    mesh = build_skin_mesh(INNER_R, OUTER_R, 1)
    x = mesh.nodes_m[mesh.hexes]
    dets = corner_jacobians(mesh.nodes_m, mesh.hexes)
    ratio = dets.min(axis=1) / dets.max(axis=1)
    edges = np.stack([np.linalg.norm(x[:, a] - x[:, b], axis=1) for a, b in HEX_EDGES], axis=1)
    aspect = edges.max(axis=1) / edges.min(axis=1)
    assert ratio.min() > 0.65
    assert aspect.max() < 1.9
    pole = np.linalg.norm(x[:, :4, :2], axis=2).min(axis=1) < 1e-12  # elements at the pole node
    assert pole.sum() == 4 * mesh.n_layers  # four quads meet at the pole, in every layer
    assert ratio[pole].min() > 0.8
    assert aspect[pole].max() < 1.9
    outer = mesh.nodes_m[mesh.outer_nodes][mesh.quads]
    side = np.linalg.norm(outer - np.roll(outer, -1, axis=1), axis=2)
    assert 0.009 < side.min() and side.max() < 0.0135
    u = np.roll(outer, 1, axis=1) - outer
    w = np.roll(outer, -1, axis=1) - outer
    cosine = np.einsum("qki,qki->qk", u, w) / np.linalg.norm(u, axis=2) / np.linalg.norm(w, axis=2)
    angles = np.degrees(np.arccos(cosine))
    assert angles.min() > 60.0 and angles.max() < 121.0


def test_quality_does_not_degrade_with_refinement() -> None:
    """Refinement makes the elements more regular (Jacobian ratio rises toward 1)."""
    ratios = []
    for level in (1, 2):
        mesh = build_skin_mesh(INNER_R, OUTER_R, level)
        dets = corner_jacobians(mesh.nodes_m, mesh.hexes)
        ratios.append((dets.min(axis=1) / dets.max(axis=1)).min())
    assert ratios[1] > ratios[0]


def test_volume_converges_to_the_hemispherical_shell() -> None:
    """Trilinear hexes under-fill the sphere by O(h^2): error ratios 4 and 9/4 for L = 1, 2, 3."""
    exact = 2.0 / 3.0 * math.pi * (OUTER_R**3 - INNER_R**3)
    errors = []
    for level in (1, 2, 3):
        mesh = build_skin_mesh(INNER_R, OUTER_R, level)
        _, vol0, _ = reference_quantities(mesh.nodes_m, mesh.hexes)
        errors.append(exact - vol0.sum())
    assert all(e > 0.0 for e in errors)  # chords cut inside the sphere
    assert errors[0] / exact < 0.012  # measured 1.07 %
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)
    assert errors[1] / errors[2] == pytest.approx(9.0 / 4.0, rel=0.05)


def test_diameter_changes_thickness_not_core() -> None:
    thin = build_skin_mesh(INNER_R, INNER_R + 0.010, 1)
    thick = build_skin_mesh(INNER_R, INNER_R + 0.018, 1)
    np.testing.assert_allclose(thin.nodes_m[thin.inner_nodes], thick.nodes_m[thick.inner_nodes])
    assert np.linalg.norm(thick.nodes_m[thick.outer_nodes], axis=1).min() == pytest.approx(
        INNER_R + 0.018, rel=1e-14
    )


@pytest.mark.parametrize(("divisions", "layers"), [(10, 4), (20, 2), (14, 3), (4, 1)])
def test_divisions_and_layers_refine_one_direction_each(divisions: int, layers: int) -> None:
    mesh = build_skin_mesh(INNER_R, OUTER_R, 1, divisions=divisions, layers=layers)
    # 3 n^2 quads per surface (the pole face n x n, four half side faces n x n/2)
    assert mesh.quads.shape[0] == 3 * divisions**2
    assert mesh.n_layers == layers
    assert mesh.n_elements == 3 * divisions**2 * layers
    assert len(boundary_edges(mesh.quads)) == 4 * divisions
    r = np.linalg.norm(mesh.nodes_m, axis=1)
    ns = mesh.n_surface_nodes
    for layer, radius in enumerate(np.linspace(INNER_R, OUTER_R, layers + 1)):
        np.testing.assert_allclose(r[layer * ns : (layer + 1) * ns], radius, rtol=1e-14)


def test_level_is_the_default_of_divisions_and_layers() -> None:
    level2 = build_skin_mesh(INNER_R, OUTER_R, 2)
    explicit = build_skin_mesh(INNER_R, OUTER_R, 1, divisions=20, layers=4)
    np.testing.assert_array_equal(level2.nodes_m, explicit.nodes_m)
    np.testing.assert_array_equal(level2.hexes, explicit.hexes)


@pytest.mark.parametrize(("divisions", "layers"), [(9, 2), (2, 2), (10, 0)])
def test_bad_divisions_or_layers(divisions: int, layers: int) -> None:
    with pytest.raises(ValueError, match="divisions|layers"):
        build_skin_mesh(INNER_R, OUTER_R, 1, divisions=divisions, layers=layers)


@pytest.mark.parametrize(
    ("inner", "outer", "level"), [(0.08, 0.07, 1), (0.0, 0.08, 1), (0.07, 0.08, 0)]
)
def test_bad_arguments(inner: float, outer: float, level: int) -> None:
    with pytest.raises(ValueError, match="radii|level"):
        build_skin_mesh(inner, outer, level)


@pytest.mark.parametrize("turn_deg", [7.5, -40.0])
def test_a_turned_mesh_is_the_mesh_turned_about_y(turn_deg: float) -> None:
    """The turn is a rigid rotation about the body y axis (its pole from -z towards +x):
    same connectivity, every node turned, the pole and the rim turned with it."""
    flat = build_skin_mesh(INNER_R, OUTER_R, 1)
    mesh = build_skin_mesh(INNER_R, OUTER_R, 1, turn_deg=turn_deg)
    t = np.radians(turn_deg)
    r_y = np.array([[np.cos(t), 0.0, np.sin(t)], [0.0, 1.0, 0.0], [-np.sin(t), 0.0, np.cos(t)]])
    np.testing.assert_allclose(mesh.nodes_m, flat.nodes_m @ r_y, atol=1e-15)
    assert np.array_equal(mesh.hexes, flat.hexes) and np.array_equal(mesh.quads, flat.quads)
    np.testing.assert_allclose(mesh.pole_axis, [np.sin(t), 0.0, -np.cos(t)], atol=1e-15)
    lowest = mesh.outer_nodes[np.argmax(mesh.nodes_m[mesh.outer_nodes] @ mesh.pole_axis)]
    np.testing.assert_allclose(mesh.nodes_m[lowest], OUTER_R * mesh.pole_axis, atol=1e-12)
    height = mesh.nodes_m[mesh.inner_nodes] @ -mesh.pole_axis
    assert height.max() < 1e-12 and np.sum(np.abs(height) < 1e-12) == 40  # the rim's 40 nodes
    assert (corner_jacobians(mesh.nodes_m, mesh.hexes) > 0.0).all()
