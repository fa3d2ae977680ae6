"""Element forces and the successor of every element (the paper's matrix A, one entry per row).

Each element carries the mean force of its vertices, applied at its centroid.
Its successor is the neighbour across the face that the ray from the centroid
along that force leaves through. With barycentric coordinates ``lambda_k``
(all equal to 1/(d+1) at the centroid) the ray leaves through the face
opposite the vertex whose coordinate falls fastest, ``argmin_k grad(lambda_k) . F``,
so one small matrix product per element finds it.
"""

from __future__ import annotations

import numpy as np

from handeval.region.triangulation import Triangulation


def element_forces(tri: Triangulation, forces: np.ndarray) -> np.ndarray:
    """Mean of the vertex forces of every element.

    Parameters
    ----------
    tri : Triangulation
    forces : (n, d) float, N

    Returns
    -------
    (m, d) float, N
    """
    d = tri.ndim
    out = forces[tri.simplices[:, 0]].copy()
    for k in range(1, d + 1):
        out += forces[tri.simplices[:, k]]
    out /= d + 1
    return out


def exit_faces(tri: Triangulation, force: np.ndarray, elements: np.ndarray | None = None) -> np.ndarray:
    """Local index (0..d) of the face each element's centroid ray leaves through.

    Parameters
    ----------
    tri : Triangulation
    force : (m, d) float
        Element forces (only their directions matter).
    elements : (k,) int, optional
        Restrict to these elements (``force`` is then (k, d)).

    Returns
    -------
    (m,) or (k,) int
        Face k is the face opposite vertex k (SciPy's ``neighbors`` convention).

    Notes
    -----
    Ties (a ray through an edge or a vertex) go to the lowest local index:
    deterministic, part of the mesh artefact.

    Flat elements (zero volume, see :data:`~handeval.region.triangulation.FLAT_RTOL`)
    have no barycentric coordinates. Their faces lie on two sides of their
    plane; the ray leaves towards the side the force points to (faces whose
    neighbour lies on that side), and among those through the face whose centre
    is most nearly in the force's direction. A force in the plane only uses the
    second criterion.
    """
    idx = np.arange(tri.n_elements) if elements is None else np.asarray(elements)
    rates = np.einsum("ekj,ej->ek", tri.bary_grad[idx], force)
    faces = np.argmin(rates, axis=1)
    flat = tri.flat[idx]
    if flat.any():
        fd = tri.flat_data()
        pos = np.searchsorted(fd["index"], idx[flat])
        f = force[flat]
        fnorm = np.linalg.norm(f, axis=1)
        fnorm[fnorm == 0] = 1.0
        through = np.einsum("fj,fj->f", f, fd["normal"][pos]) / fnorm
        through[np.abs(through) <= 1e-9] = 0.0
        primary = fd["side"][pos] * np.sign(through)[:, None]  # +1 favourable side, -1 wrong side
        face_dir = fd["face_dir"][pos]
        dn = np.linalg.norm(face_dir, axis=2)
        dn[dn == 0] = 1.0
        secondary = np.einsum("fkj,fj->fk", face_dir, f) / (dn * fnorm[:, None])
        faces[flat] = np.argmax(4.0 * primary + secondary, axis=1)
    return faces


def successors(
    tri: Triangulation, force: np.ndarray, moving: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Successor of every element.

    Parameters
    ----------
    tri : Triangulation
    force : (m, d) float
        Element forces.
    moving : (m,) bool
        Elements that move (force above the sink threshold, not excluded).

    Returns
    -------
    successor : (m,) int
        The next element, -1 for none (sinks, excluded elements, rays leaving the hull).
    exits : (m,) bool
        Moving elements whose ray leaves the mesh through a hull face.
    """
    succ = np.full(tri.n_elements, -1, dtype=np.int64)
    idx = np.flatnonzero(moving)
    faces = exit_faces(tri, force[idx], idx)
    nxt = tri.neighbors[idx, faces]
    succ[idx] = nxt
    exits = np.zeros(tri.n_elements, dtype=bool)
    exits[idx[nxt < 0]] = True
    return succ, exits
