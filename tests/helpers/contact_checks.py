"""Contact checks independent of the closed-form wrench cone: corner forces by linear programming."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from mmh_drake.dynamics.contact_cone import FootContact


def realizable_by_corners(contact: FootContact, w: np.ndarray, tol: float = 0.0) -> bool:
    """Is wrench w (6,: f, tau in C, about the centre) a sum of forces at the rectangle's
    four corners inside the friction pyramids of coefficient ``contact.mu``? (An LP; ``tol``
    (N) of slack on each pyramid face, for wrenches found by a solver to its tolerance.)"""
    P = contact.corners_C()
    A_eq = np.zeros((6, 12))
    A_ub = []
    for i, p in enumerate(P):
        A_eq[:3, 3 * i:3 * i + 3] = np.eye(3)
        A_eq[3:, 3 * i:3 * i + 3] = [[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]]
        for j in (0, 1):
            for s in (1.0, -1.0):
                row = np.zeros(12)
                row[3 * i + j], row[3 * i + 2] = s, -contact.mu
                A_ub.append(row)
    res = linprog(np.zeros(12), A_ub=np.array(A_ub), b_ub=np.full(len(A_ub), tol), A_eq=A_eq, b_eq=w,
                  bounds=[(None, None), (None, None), (-tol, None)] * 4, method="highs")
    return res.status == 0
