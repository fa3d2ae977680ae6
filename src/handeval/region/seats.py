"""Seats inside an element: stable zeros of the force along the palm, interpolated linearly on a palm face.

The streamlines of :mod:`handeval.region.successor` follow the element-wise
*constant* force (the mean of the vertices). A seat narrower than an element
(the object pressed into a notch between a finger and the palm, a few
millimetres wide on a 10 mm grid) has vertex forces along the palm that point
towards each other across the element; their mean points one way, and the
streamline slides through the seat and on. The linear interpolant of the same
vertex forces has the zero that the mean hides.

On each *palm face* (a hull face of the mesh at the seat height, where the
object touches the palm: ``d`` vertices in the palm plane) the force along the
palm, interpolated linearly between its vertices, is ``t(x) = t0 + J (x - x0)``
with ``J`` the (d-1, d-1) Jacobian. The face holds a **seat** when

- ``t`` vanishes inside the face (barycentric coordinates of the zero all
  non-negative, to :data:`ON_FACE_LAMBDA`);
- the interpolated force there presses the object onto the palm by more than
  the sink threshold (a zero of a force that does not press is no grasp);
- the zero is stable: no eigenvalue of ``J`` has a real part above
  ``threshold / h`` (``h`` the face's size). Paths near the zero move towards it
  (negative eigenvalues) or stay put along a neutral line (an eigenvalue within
  the tolerance: a force along the face of a box finger that changes by less
  than the sink threshold across the face), never away from it. At a saddle
  one eigenvalue is positive, and the face holds no seat.

The element of a seat face is where the streamlines that enter it end
(:func:`handeval.region.acquisition.acquisition_regions`, stable goal only), and
a rest whose paths end at a seat is stable (:attr:`handeval.region.rests.Rests.seated`).
The test reads the field only at the face's own vertices, so it does not
depend on how the elements around the seat fall, and it is exact for a field
that is linear across the face.
"""

from __future__ import annotations

import numpy as np

from handeval.region.triangulation import Triangulation

#: A zero of the interpolated force counts as inside a face down to this barycentric coordinate: round-off
#: of the 2x2 (3x3) solve, so that a zero on an edge belongs to both faces.
ON_FACE_LAMBDA = 1e-9


def tangent_basis(palm_normal: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the palm plane, (d-1, d) float: rows orthogonal to the unit ``palm_normal`` (d,)."""
    n = np.asarray(palm_normal, dtype=np.float64)
    d = len(n)
    # Gram-Schmidt on the axes, starting from those least aligned with the normal (deterministic).
    rows: list[np.ndarray] = []
    for k in np.argsort(np.abs(n), kind="stable"):
        v = np.eye(d)[k] - n[k] * n
        for r in rows:
            v = v - (v @ r) * r
        norm = np.linalg.norm(v)
        if norm > 1e-6:
            rows.append(v / norm)
        if len(rows) == d - 1:
            break
    return np.array(rows)


def palm_seats(
    tri: Triangulation,
    point_force: np.ndarray,
    palm_faces: np.ndarray,
    palm_center: np.ndarray,
    palm_normal: np.ndarray,
    threshold: float,
) -> np.ndarray:
    """Elements with a seat on one of their palm faces (module docstring), (m,) bool.

    Parameters
    ----------
    tri : Triangulation
    point_force : (n, d) float, N
        The field at the mesh's points (zero at invalid points).
    palm_faces : (m, d+1) bool
        ``palm_faces[e, k]``: the face opposite vertex k of element e is a palm
        face (a hull face at the seat height, of a non-excluded element).
    palm_center, palm_normal : (d,) float
        A point of the palm plane (m) and its unit normal.
    threshold : float, N
        The sink threshold: the seat must press the object onto the palm by
        more, and sets the neutral tolerance of the stability test.
    """
    m, dp1 = tri.simplices.shape
    d = dp1 - 1
    out = np.zeros(m, dtype=bool)
    element, opposite = np.nonzero(palm_faces)
    if len(element) == 0:
        return out
    # The face's d vertices: the element's vertices but the opposite one, in their local order.
    local = np.array([[j for j in range(dp1) if j != k] for k in range(dp1)])  # (d+1, d)
    vertices = tri.simplices[element[:, None], local[opposite]]  # (q, d)
    basis = tangent_basis(palm_normal)  # (d-1, d)
    where = (tri.points[vertices] - palm_center) @ basis.T  # (q, d, d-1) positions in the palm plane
    force = point_force[vertices]  # (q, d, d)
    along = force @ basis.T  # (q, d, d-1) force along the palm
    into = -(force @ palm_normal)  # (q, d) force pressing onto the palm
    # Zero of the interpolant: sum_i lambda_i t_i = 0, sum_i lambda_i = 1 (d equations, d unknowns).
    system = np.concatenate([np.swapaxes(along, 1, 2), np.ones((len(element), 1, d))], axis=1)  # (q, d, d)
    rhs = np.zeros((len(element), d))
    rhs[:, -1] = 1.0
    solvable = np.abs(np.linalg.det(system)) > 0
    lam = np.full((len(element), d), -1.0)
    if solvable.any():
        lam[solvable] = np.linalg.solve(system[solvable], rhs[solvable][..., None])[..., 0]
    inside = (lam >= -ON_FACE_LAMBDA).all(axis=1)
    pressed = np.einsum("qi,qi->q", lam, into) > threshold
    # Jacobian of the interpolated force along the palm: T = J E with E, T the edges from vertex 0.
    edges = np.swapaxes(where[:, 1:] - where[:, :1], 1, 2)  # (q, d-1, d-1), columns: edges
    changes = np.swapaxes(along[:, 1:] - along[:, :1], 1, 2)  # (q, d-1, d-1)
    size = np.abs(np.linalg.det(edges)) ** (1.0 / max(d - 1, 1))
    candidate = np.flatnonzero(inside & pressed & (size > 0))
    if len(candidate) == 0:
        return out
    jacobian = changes[candidate] @ np.linalg.inv(edges[candidate])
    growth = np.linalg.eigvals(jacobian).real.max(axis=1)  # N/m: the fastest a displacement grows
    stable = growth <= threshold / size[candidate]
    out[element[candidate[stable]]] = True
    return out
