"""Time the curvature-limited fit (issue 16) with its QPs solved by Clarabel (as shipped) and
by OSQP, and SciPy's SLSQP on the whole nonlinear problem, on planner-sized corners (a chain
of 0.3 m points turning by 120-160 degrees, a control point per 4 m, limit 1 1/m).

    pip install osqp && python scripts/curvature_solvers.py
"""

import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

import encircle.planning.curvature as limited
from encircle.planning.fitting import (
    chord_length,
    chord_parameters,
    fit_bspline,
    number_of_control_points,
)
from encircle.planning.reference_solver import fit_bspline_slsqp_limited

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_curvature_limited import _corner_chain


class OSQPSolver:
    """Clarabel's DefaultSolver interface (P, q, A, b, cones, settings) over OSQP."""

    def __init__(self, p, q, a, b, cones, settings) -> None:
        import osqp

        self.model = osqp.OSQP()
        lower = np.full(len(b), -np.inf)
        upper_p = sp.triu(p, format="csc")
        self.model.setup(
            P=upper_p, q=q, A=a, l=lower, u=b, verbose=False, eps_abs=1e-7, eps_rel=1e-7
        )

    def solve(self):
        return self.model.solve()


def cases():
    for angle in (120.0, 140.0, 150.0, 160.0):
        pts = _corner_chain(angle, seed=0)
        n = number_of_control_points(chord_length(pts), 4.0) + 3
        yield angle, pts, n, chord_parameters(pts, n)


def timed(fit, repeat: int = 5) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fit()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times)), out


def main() -> None:
    rows = list(cases())
    for label, solver in (("clarabel", None), ("osqp", OSQPSolver)):
        if solver is not None:
            limited.clarabel.DefaultSolver = solver
        for angle, pts, n, g in rows:
            ms, r = timed(
                lambda p=pts, n=n, g=g: limited.fit_bspline_limited(p, n, 0.05, 0.01, 1.0, gamma=g)
            )
            print(f"{label:8s} {angle:5.0f} deg: {ms:7.1f} ms, cost {r.fit.cost:.3f}, met {r.met}")
    for angle, pts, n, g in rows:
        closed = fit_bspline(pts, n, 0.05, 0.01, gamma=g)
        ms_closed, _ = timed(lambda p=pts, n=n, g=g: fit_bspline(p, n, 0.05, 0.01, gamma=g))
        x0 = np.concatenate((closed.control_points[:, 0], closed.control_points[:, 1]))
        ms, (_, cost, res) = timed(
            lambda p=pts, n=n, g=g, x0=x0: fit_bspline_slsqp_limited(
                p, g, n, 0.05, 0.01, 1.0, x0=x0
            ),
            repeat=1,
        )
        print(
            f"slsqp    {angle:5.0f} deg: {ms:7.1f} ms, cost {cost:.3f} ({res.message}); "
            f"closed form {ms_closed:.2f} ms"
        )


if __name__ == "__main__":
    main()
