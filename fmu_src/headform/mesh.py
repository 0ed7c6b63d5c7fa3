"""Hexahedral mesh of the hollow hemispherical vinyl skin.

The skin surface is an equi-angular projected cube-sphere restricted to the lower hemisphere of
the body frame (z <= 0, the impact side): one cube face of ``n x n`` quads around the pole plus the
lower halves (``n x n/2``) of the four side faces, with ``n = 10 * level``. At level 1 that is 300
quads and 321 nodes per surface and 40 edges on the rim; ``2 * level`` element layers through the
thickness give 600 hexahedra and 963 nodes, the seed paper's mesh. ``divisions`` (n) and
``layers`` override the level in one direction each, for convergence studies that refine in-plane
and through the thickness apart. Node layer 0 is the inner surface (bonded to the rigid core), the
last layer the outer (contact) surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SkinMesh:
    nodes_m: np.ndarray
    """(n_nodes, 3) reference coordinates, body frame, origin at the sphere centre."""
    hexes: np.ndarray
    """(n_elements, 8) node indices, standard hex8 ordering, positive volume."""
    quads: np.ndarray
    """(n_quads, 4) surface connectivity (indices into one node layer), outward ordered."""
    n_surface_nodes: int
    n_layers: int

    @property
    def n_nodes(self) -> int:
        return int(self.nodes_m.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.hexes.shape[0])

    @property
    def inner_nodes(self) -> np.ndarray:
        return np.arange(self.n_surface_nodes)

    @property
    def outer_nodes(self) -> np.ndarray:
        return np.arange(self.n_surface_nodes) + self.n_layers * self.n_surface_nodes


def _cube_sphere_lower_hemisphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit-sphere points and quads of the lower hemisphere of an equi-angular cube-sphere."""
    if n % 2:
        raise ValueError(f"cube-sphere face division n={n} must be even")
    angles = np.linspace(-0.25 * np.pi, 0.25 * np.pi, n + 1)
    t = np.tan(angles)
    points: list[np.ndarray] = []
    quads: list[tuple[int, int, int, int]] = []

    def add_face(grid: np.ndarray) -> None:
        rows, cols = grid.shape[:2]
        base = sum(p.shape[0] for p in points)
        points.append(grid.reshape(-1, 3))
        for i in range(rows - 1):
            for j in range(cols - 1):
                a = base + i * cols + j
                quads.append((a, a + cols, a + cols + 1, a + 1))

    u, w = np.meshgrid(t, t, indexing="ij")
    add_face(np.stack([u, w, -np.ones_like(u)], axis=-1))
    lower = t[: n // 2 + 1]
    for axis, sign in ((0, 1.0), (1, 1.0), (0, -1.0), (1, -1.0)):
        a, b = np.meshgrid(t, lower, indexing="ij")
        grid = np.empty(a.shape + (3,))
        grid[..., axis] = sign
        grid[..., 1 - axis] = a
        grid[..., 2] = b
        add_face(grid)

    cube = np.concatenate(points)
    unit = cube / np.linalg.norm(cube, axis=1, keepdims=True)
    key = np.round(unit * 1e9).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    pts = unit[first[order]]
    quad_arr = rank[inverse.ravel()][np.asarray(quads)]
    centres = pts[quad_arr].mean(axis=1)
    normals = np.cross(
        pts[quad_arr[:, 1]] - pts[quad_arr[:, 0]], pts[quad_arr[:, 3]] - pts[quad_arr[:, 0]]
    )
    flip = np.einsum("ij,ij->i", normals, centres) < 0.0
    quad_arr[flip] = quad_arr[flip][:, ::-1]
    return pts, quad_arr


def build_skin_mesh(
    inner_radius_m: float,
    outer_radius_m: float,
    level: int = 1,
    divisions: int | None = None,
    layers: int | None = None,
) -> SkinMesh:
    """Skin mesh between the core radius and the outer radius at refinement ``level`` (>= 1):
    ``divisions`` (even, >= 4; default ``10 * level``) quads along an edge of the pole face and
    ``layers`` (>= 1; default ``2 * level``) element layers through the thickness."""
    if not (isinstance(level, int) and level >= 1):
        raise ValueError(f"mesh level must be an integer >= 1, got {level!r}")
    n = 10 * level if divisions is None else divisions
    n_layers = 2 * level if layers is None else layers
    if not (isinstance(n, int) and n >= 4 and n % 2 == 0):
        raise ValueError(f"mesh divisions must be an even integer >= 4, got {n!r}")
    if not (isinstance(n_layers, int) and n_layers >= 1):
        raise ValueError(f"mesh layers must be an integer >= 1, got {n_layers!r}")
    if not 0.0 < inner_radius_m < outer_radius_m:
        raise ValueError(
            f"radii must satisfy 0 < inner ({inner_radius_m}) < outer ({outer_radius_m})"
        )
    unit, quads = _cube_sphere_lower_hemisphere(n)
    radii = np.linspace(inner_radius_m, outer_radius_m, n_layers + 1)
    ns = unit.shape[0]
    nodes = np.concatenate([r * unit for r in radii])
    hexes = np.empty((quads.shape[0] * n_layers, 8), dtype=np.int64)
    for k in range(n_layers):
        block = hexes[k * quads.shape[0] : (k + 1) * quads.shape[0]]
        # The quads are ordered counter-clockwise seen from outside, so bottom face (inner layer)
        # in the same order plus the top face (outer layer) gives a positive hex8 orientation.
        block[:, :4] = quads + k * ns
        block[:, 4:] = quads + (k + 1) * ns
    return SkinMesh(nodes, hexes, quads, ns, n_layers)
