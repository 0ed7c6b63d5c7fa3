"""Hexahedral mesh of the hollow hemispherical vinyl skin.

The skin surface is an equi-angular projected cube-sphere restricted to the lower hemisphere of
the body frame (z <= 0, the impact side): one cube face of ``n x n`` quads around the pole plus the
lower halves (``n x n/2``) of the four side faces, with ``n = 10 * level``. At level 1 that is 300
quads and 321 nodes per surface and 40 edges on the rim; ``2 * level`` element layers through the
thickness give 600 hexahedra and 963 nodes, the seed paper's mesh. ``divisions`` (n) and
``layers`` override the level in one direction each, for convergence studies that refine in-plane
and through the thickness apart. Node layer 0 is the inner surface (bonded to the rigid core), the
last layer the outer (contact) surface.

Graded meshes (``pole_grading``, ``side_rows``) keep the topology of the cube-sphere and move or
drop node lines: the pole face's lines are finer at the pole than at the face's edge (the
vertical drops' contact patch, smallest at low drops, lands there), and the side faces carry
fewer node rows whose spacing grows from the pole face's edge step towards the rim, where no
drop of the GTR 9 angles (up to 40 deg off the pole at the child's) makes contact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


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


QUARTER_PI = 0.25 * np.pi


def pole_face_angles(n: int, grading: float = 0.0) -> np.ndarray:
    """Equi-angular coordinates (rad, -pi/4..pi/4) of the ``n + 1`` node lines of the pole face
    along each axis: pi/4 g(x) at x = -1..1 evenly spaced, g(x) = x (1 - a + a x^2) with
    a = ``grading`` in [0, 0.5], so that the step is (1 - a) times the uniform one at the pole
    and grows monotonically (g'' > 0 for x > 0) to (1 + 2 a) times it at the face's edge; a = 0
    is the uniform equi-angular spacing."""
    if grading == 0.0:
        return np.linspace(-QUARTER_PI, QUARTER_PI, n + 1)
    x = np.linspace(-1.0, 1.0, n + 1)
    return QUARTER_PI * x * (1.0 - grading + grading * x * x)


def max_side_rows(n: int, grading: float = 0.0) -> int:
    """The most node rows a side face can have (:func:`side_row_angles`): as many steps of the
    pole face's edge step as fit between the pole face and the rim (n / 2 with no grading)."""
    angles = pole_face_angles(n, grading)
    return int(QUARTER_PI / (angles[-1] - angles[-2]) + 1e-9)


def side_row_angles(n: int, rows: int, grading: float = 0.0) -> np.ndarray:
    """Equi-angular coordinates (rad, -pi/4 at the pole face's edge to 0 at the rim) of the
    ``rows + 1`` node rows of the side faces, 1 <= rows <= :func:`max_side_rows`: steps growing
    geometrically from the pole face's step at its edge (so the spacing is continuous across
    the face's edge) with the ratio that makes ``rows`` of them reach the rim."""
    if not 1 <= rows <= max_side_rows(n, grading):
        raise ValueError(f"side rows must be 1..{max_side_rows(n, grading)}, got {rows}")
    if grading == 0.0 and rows == n // 2:
        return np.linspace(-QUARTER_PI, QUARTER_PI, n + 1)[: n // 2 + 1]
    angles = pole_face_angles(n, grading)
    step = float(angles[-1] - angles[-2])
    powers = np.arange(rows)
    if rows * step >= QUARTER_PI * (1.0 - 1e-12):
        ratio = 1.0
    else:
        ratio = brentq(lambda q: step * np.sum(q**powers) - QUARTER_PI, 1.0, QUARTER_PI / step)
    steps = step * ratio**powers
    return -QUARTER_PI + np.concatenate([[0.0], np.cumsum(steps * (QUARTER_PI / steps.sum()))])


def _cube_sphere_lower_hemisphere(
    n: int, side_rows: int | None = None, pole_grading: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Unit-sphere points and quads of the lower hemisphere of an equi-angular cube-sphere
    (``side_rows`` None: :func:`max_side_rows`)."""
    if n % 2:
        raise ValueError(f"cube-sphere face division n={n} must be even")
    t = np.tan(pole_face_angles(n, pole_grading))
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
    rows = max_side_rows(n, pole_grading) if side_rows is None else side_rows
    lower = np.tan(side_row_angles(n, rows, pole_grading))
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
    side_rows: int | None = None,
    pole_grading: float = 0.0,
) -> SkinMesh:
    """Skin mesh between the core radius and the outer radius at refinement ``level`` (>= 1):
    ``divisions`` (even, >= 4; default ``10 * level``) quads along an edge of the pole face,
    ``layers`` (>= 1; default ``2 * level``) element layers through the thickness, the pole
    face graded by ``pole_grading`` in [0, 0.5] (:func:`pole_face_angles`) and ``side_rows``
    node rows on the side faces (:func:`side_row_angles`; None: as many as fit, n / 2 with no
    grading). The defaults give the uniform equi-angular mesh."""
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
    if not 0.0 <= pole_grading <= 0.5:
        raise ValueError(f"mesh pole grading must be in [0, 0.5], got {pole_grading!r}")
    if side_rows is not None and not (
        isinstance(side_rows, int) and 1 <= side_rows <= max_side_rows(n, pole_grading)
    ):
        raise ValueError(
            f"mesh side rows must be an integer 1..{max_side_rows(n, pole_grading)}, "
            f"got {side_rows!r}"
        )
    unit, quads = _cube_sphere_lower_hemisphere(n, side_rows, pole_grading)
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
