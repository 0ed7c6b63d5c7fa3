"""Hexahedral mesh of the hollow hemispherical vinyl skin.

The skin surface is an equi-angular projected cube-sphere restricted to the lower hemisphere of
the body frame (z <= 0, the impact side): one cube face of ``n x n`` quads around the pole plus the
lower halves (``n x n/2``) of the four side faces, with ``n = 10 * level``. At level 1 that is 300
quads and 321 nodes per surface and 40 edges on the rim; ``2 * level`` element layers through the
thickness give 600 hexahedra and 963 nodes, the seed paper's mesh. ``divisions`` (n) and
``layers`` override the level in one direction each, for convergence studies that refine in-plane
and through the thickness apart. Node layer 0 is the inner surface (bonded to the rigid core), the
last layer the outer (contact) surface.

Graded meshes keep the topology of the cube-sphere: ``side_rows`` gives the side faces fewer node
rows, their spacing growing geometrically from the pole face's step towards the rim, and
``pole_grading`` then moves every node along its meridian towards the pole
(:func:`polar_grading`): at a = 0.22 finer than the uniform mesh within 44 deg of the pole (the
vertical drops' patches reach 14 deg at 200 mm, 20 deg at 950 mm, the adult's at 25 deg 41 deg),
coarser towards the rim (the child's patch at 40 deg reaches 55 deg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from headform.rigid import y_rotation

QUARTER_PI = 0.25 * np.pi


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
    turn_deg: float = 0.0
    """The turn of the mesh about the body y axis (:func:`build_skin_mesh`)."""

    @property
    def n_nodes(self) -> int:
        return int(self.nodes_m.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.hexes.shape[0])

    @property
    def pole_axis(self) -> np.ndarray:
        """Unit vector from the sphere centre to the mesh's pole, body frame."""
        return _turned(np.array([0.0, 0.0, -1.0]), self.turn_deg)

    @property
    def inner_nodes(self) -> np.ndarray:
        return np.arange(self.n_surface_nodes)

    @property
    def outer_nodes(self) -> np.ndarray:
        return np.arange(self.n_surface_nodes) + self.n_layers * self.n_surface_nodes


def _turned(points: np.ndarray, turn_deg: float) -> np.ndarray:
    """Body-frame points (rows) turned with the headform's impact angle ``turn_deg``: by
    R_y(turn)^T, which takes the body direction that meets the plate at that angle to the
    pole's (:func:`headform.rigid.y_rotation`)."""
    return points @ y_rotation(np.radians(turn_deg))


def polar_grading(theta: np.ndarray, grading: float) -> np.ndarray:
    """The graded mesh's polar angle (rad from the pole, 0..pi/2) of a node at ``theta`` on the
    uniform mesh: f(theta) = theta (1 - a + a s^2), s = theta / (pi/2), a = ``grading`` in
    [0, 0.5]. f keeps the pole and the rim, and its slope 1 - a + 3 a s^2 (monotone, > 0) is
    1 - a at the pole, below 1 for theta < 52 deg (f < 44 deg at a = 0.22) and 1 + 2 a at the
    rim."""
    s = theta / (2.0 * QUARTER_PI)
    return theta * (1.0 - grading + grading * s * s)


def side_row_angles(n: int, rows: int) -> np.ndarray:
    """Equi-angular coordinates (rad, -pi/4 at the pole face's edge to 0 at the rim) of the
    ``rows + 1`` node rows of the side faces, 1 <= rows <= n / 2: steps growing geometrically
    from the pole face's step pi / (2 n) (the spacing is continuous across the face's edge) with
    the ratio that makes ``rows`` of them reach the rim; ``rows = n / 2`` is the uniform mesh."""
    if not 1 <= rows <= n // 2:
        raise ValueError(f"side rows must be 1..{n // 2}, got {rows}")
    uniform = np.linspace(-QUARTER_PI, QUARTER_PI, n + 1)[: n // 2 + 1]
    if rows == n // 2:
        return uniform
    step = 2.0 * QUARTER_PI / n
    powers = np.arange(rows)
    # the ratio q > 1 with step (1 + q + ... + q^(rows-1)) = pi/4: the polynomial's one real
    # root above 1 (numpy, so that the solver needs no scipy)
    roots = np.roots(np.r_[np.ones(rows - 1), 1.0 - QUARTER_PI / step])
    ratio = float(max(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0.0))
    steps = step * ratio**powers
    return -QUARTER_PI + np.concatenate([[0.0], np.cumsum(steps * (QUARTER_PI / steps.sum()))])


def _cube_sphere_lower_hemisphere(
    n: int, side_rows: int | None = None, pole_grading: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Unit-sphere points and quads of the lower hemisphere of an equi-angular cube-sphere with
    ``side_rows`` (None: n / 2) rows on the side faces, graded by ``pole_grading``."""
    if n % 2:
        raise ValueError(f"cube-sphere face division n={n} must be even")
    angles = np.linspace(-QUARTER_PI, QUARTER_PI, n + 1)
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
    lower = t[: n // 2 + 1] if side_rows is None else np.tan(side_row_angles(n, side_rows))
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
    if pole_grading:
        rho = np.hypot(pts[:, 0], pts[:, 1])
        theta = np.arctan2(rho, -pts[:, 2])
        graded = polar_grading(theta, pole_grading)
        # sin(f) / sin(theta) scales the horizontal components; its limit at the pole is f'(0)
        scale = np.where(rho > 0.0, np.sin(graded) / np.maximum(rho, 1e-300), 1.0 - pole_grading)
        pts = np.column_stack([scale * pts[:, 0], scale * pts[:, 1], -np.cos(graded)])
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
    turn_deg: float = 0.0,
) -> SkinMesh:
    """Skin mesh between the core radius and the outer radius at refinement ``level`` (>= 1):
    ``divisions`` (even, >= 4; default ``10 * level``) quads along an edge of the pole face,
    ``layers`` (>= 1; default ``2 * level``) element layers through the thickness, ``side_rows``
    node rows on the side faces (1..n / 2, :func:`side_row_angles`; None: n / 2) and the nodes'
    polar angles graded by ``pole_grading`` in [0, 0.5] (:func:`polar_grading`), the whole mesh
    turned by ``turn_deg`` about the body y axis (its pole from -z towards +x). The defaults
    give the uniform equi-angular mesh."""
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
    if side_rows is not None and not (isinstance(side_rows, int) and 1 <= side_rows <= n // 2):
        raise ValueError(f"mesh side rows must be an integer 1..{n // 2}, got {side_rows!r}")
    unit, quads = _cube_sphere_lower_hemisphere(n, side_rows, pole_grading)
    radii = np.linspace(inner_radius_m, outer_radius_m, n_layers + 1)
    ns = unit.shape[0]
    unit = _turned(unit, turn_deg)
    nodes = np.concatenate([r * unit for r in radii])
    hexes = np.empty((quads.shape[0] * n_layers, 8), dtype=np.int64)
    for k in range(n_layers):
        block = hexes[k * quads.shape[0] : (k + 1) * quads.shape[0]]
        # The quads are ordered counter-clockwise seen from outside, so bottom face (inner layer)
        # in the same order plus the top face (outer layer) gives a positive hex8 orientation.
        block[:, :4] = quads + k * ns
        block[:, 4:] = quads + (k + 1) * ns
    return SkinMesh(nodes, hexes, quads, ns, n_layers, float(turn_deg))
