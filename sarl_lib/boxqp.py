"""The box-constrained trust-region QP, compiled once by cvxpy (DPP).

The step of the ML-II search where the box decides it. :func:`box_qp` returns the compiled problem for a
dimension (one per process and dimension); :meth:`BoxQP.solve` re-solves it for new data through the compiled
solver data. The solver is named explicitly (:data:`QP_SOLVER`): cvxpy's default changes between releases.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse

__all__ = ["QP_SOLVER", "BoxQP", "box_qp"]

QP_SOLVER = "CLARABEL"
#: Solver options. Clarabel: no presolve (nothing to remove; also what lets cvxpy update the solver's data
#: in place between steps) and no iterative refinement (a step needs only the ratio test's accuracy); its
#: default tolerances (1e-8) are kept. Only Clarabel is wired: its cvxpy interface passes all the data on
#: every warm call, while e.g. OSQP's compares against the previous data, which the in-place writes defeat.
_QP_OPTIONS = {"CLARABEL": {"presolve_enable": False, "iterative_refinement_enable": False}}


class BoxQP:
    """The trust-region subproblem as a compiled, re-solvable cvxpy problem.

    min_d g'd + 1/2 |U d|^2  s.t.  lo <= d <= hi,  d (n,). Built once with cvxpy Parameters g (n,), U (n, n),
    lo (n,), hi (n,); ``sum_squares(U @ d)`` keeps it DPP (``quad_form`` with a parameter matrix would not
    be). cvxpy compiles it once, and its solver data (the arrays of ``Problem.get_problem_data``) are then an
    affine function of the parameter values p = [g, U (row-major), lo, hi]:  data = M [p; 1]. M is read off
    ``get_problem_data`` at p = 0 and at each unit vector (exact, since DPP makes the map affine; once per
    dimension and process). A re-solve only forms M [p; 1] (a gather: every data entry depends on at most one
    parameter here), writes it into the compiled data in place (fixed sparsity patterns) and calls the solver
    through cvxpy's ``SolvingChain.solve_via_data`` with ``warm_start=True``, which lets cvxpy's Clarabel
    interface update the solver's data instead of rebuilding the solver. d is read from the solver's primal
    vector at the offset cvxpy gave it (checked against ``Problem.unpack_results`` at compile time). This
    skips cvxpy's per-call parameter application, reduction passes and solution inversion. The compiled data
    are shared per dimension (module cache) and written in place: not thread-safe; run parallel fits in
    processes.
    """

    def __init__(self, n: int, solver: str = QP_SOLVER) -> None:
        # late: cvxpy takes about 3 s to import, and only the trust-region search's box-decided steps need it
        import cvxpy as cp

        if solver not in _QP_OPTIONS:
            raise ValueError(f"QP solver must be one of {', '.join(map(repr, _QP_OPTIONS))}; got {solver!r}")
        self.n, self.solver, self.options = n, solver, _QP_OPTIONS[solver]
        self.d = cp.Variable(n, name="d")
        self.params = (
            cp.Parameter(n, name="g"),
            cp.Parameter((n, n), name="U"),
            cp.Parameter(n, name="lo"),
            cp.Parameter(n, name="hi"),
        )
        g, U, lo, hi = self.params
        self.problem = cp.Problem(
            cp.Minimize(g @ self.d + 0.5 * cp.sum_squares(U @ self.d)), [self.d >= lo, self.d <= hi]
        )
        if not self.problem.is_dpp():
            raise RuntimeError("the trust-region QP is not DPP")
        self._compile()
        self._offset = self._locate_d()

    def _data_at(self, p: np.ndarray) -> tuple[dict, dict[str, np.ndarray]]:
        """cvxpy's solver data at parameter values ``p``, blocks dense.

        Returns the data and its numeric blocks as dense arrays.
        """
        n = self.n
        for param, a, b in zip(
            self.params, (0, n, n + n * n, 2 * n + n * n), (n, n + n * n, 2 * n + n * n, 3 * n + n * n)
        ):
            param.value = p[a:b].reshape(param.shape)
        data, self.chain, self.inverse = self.problem.get_problem_data(
            self.solver, solver_opts=dict(self.options)
        )
        blocks = {
            k: (v.toarray() if hasattr(v, "toarray") else np.asarray(v, float))
            for k, v in data.items()
            if hasattr(v, "toarray") or isinstance(v, np.ndarray)
        }
        return data, blocks

    def _compile(self) -> None:
        """Compile, and read off the map p -> solver data.

        Block by block, the affine map p -> solver data as a gather.
        """
        n_p = self.n * self.n + 3 * self.n
        template, base = self._data_at(np.zeros(n_p))
        probes = [self._data_at(e)[1] for e in np.eye(n_p)]
        self._data, self._gathers = dict(template), []
        for key, b0 in base.items():
            sparse = hasattr(template[key], "toarray")
            if not sparse and b0.ndim != 1:
                raise RuntimeError(f"unexpected dense 2-D QP data block {key!r}")
            M = np.column_stack([(pr[key] - b0).ravel(order="F") for pr in probes])
            const = b0.ravel(order="F")
            rows = np.flatnonzero(np.any(M != 0, axis=1) | (const != 0)) if sparse else np.arange(len(const))
            M, const = M[rows], const[rows]
            if np.any(np.count_nonzero(M, axis=1) > 1):
                raise RuntimeError(f"QP data block {key!r} mixes parameters; the gather does not apply")
            idx = np.abs(M).argmax(axis=1)
            coef = M[np.arange(len(rows)), idx]
            self._data[key] = _pattern(rows, b0.shape) if sparse else np.zeros(b0.shape)
            values = self._data[key].data if sparse else self._data[key]  # views written in place
            values[:] = const
            if np.any(coef != 0):
                self._gathers.append((values, idx, coef, const))

    def _locate_d(self) -> int | None:
        """Offset of d in the solver's primal vector, or None.

        Checked at compile time against ``unpack_results``; None where it is not found.
        """
        rng = np.random.default_rng(0)
        n = self.n
        U = np.triu(rng.standard_normal((n, n))) + 3 * np.eye(n)
        raw = self._raw_solve(
            np.concatenate([rng.standard_normal(n), U.ravel(), -0.1 * np.ones(n), 0.1 * np.ones(n)])
        )
        self.problem.unpack_results(raw, self.chain, self.inverse)
        x = _primal(raw)
        for inv in self.inverse:
            offset = getattr(inv, "var_offsets", {}).get(self.d.id)
            if offset is not None and np.allclose(x[offset : offset + n], self.d.value, rtol=0, atol=1e-12):
                return int(offset)
        return None  # not found: fall back to unpack_results on every solve

    def _raw_solve(self, p: np.ndarray):
        """Write the data for parameters ``p``; call the solver."""
        for values, idx, coef, const in self._gathers:
            values[:] = coef * p[idx] + const
        return self.chain.solve_via_data(
            self.problem, dict(self._data), warm_start=True, verbose=False, solver_opts=dict(self.options)
        )

    def solve(self, g: np.ndarray, U: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The minimiser d ``(n,)`` of the QP, solved in Jacobi scaling.

        Minimises g'd + 1/2 |U d|^2 over lo <= d <= hi (``U (n, n)``, any B = U'U positive definite);
        raises RuntimeError if the solver reports no solution. The solver sees a scaled copy with data of
        order one whatever the scale of the likelihood and the conditioning of B: with D = diag(B)^-1/2
        (Jacobi scaling) and m = |D g|_inf, d = m D w where w minimises (D g / m)'w + 1/2 |U D w|^2 over lo /
        (m D) <= w <= hi / (m D), a QP whose curvature matrix has a unit diagonal and whose linear term has
        inf-norm 1 (same minimiser).
        """
        scale = 1.0 / np.sqrt(np.maximum(np.einsum("ij,ij->j", U, U), 1e-300))
        m = max(float(np.max(np.abs(g * scale))), 1e-300)
        w = self._solve_scaled(g * scale / m, U * scale[None, :], lo / (m * scale), hi / (m * scale))
        return np.clip(w * (m * scale), lo, hi)

    def _solve_scaled(self, g: np.ndarray, U: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """The minimiser of the QP for data the caller scaled.

        See :meth:`solve` for the scaling.
        """
        raw = self._raw_solve(np.concatenate([g, U.ravel(), lo, hi]))
        if self._offset is None:
            self.problem.unpack_results(raw, self.chain, self.inverse)
            d = np.full(self.n, np.nan) if self.d.value is None else np.array(self.d.value)
        else:
            d = _primal(raw)[self._offset : self._offset + self.n]
        if d.shape != (self.n,) or not np.all(np.isfinite(d)) or _status(raw) not in _SOLVED:
            raise RuntimeError(
                f"{self.solver} returned no solution to the trust-region QP (status {_status(raw)})"
            )
        return d


_SOLVED = ("solved", "almostsolved")


def _pattern(rows: np.ndarray, shape: tuple):
    """Zero CSC matrix of ``shape`` with the pattern ``rows``.

    ``rows`` are flat indices, column-major, sorted.
    """
    m, ncol = shape
    indptr = np.searchsorted(rows, np.arange(ncol + 1) * m).astype(np.int32)
    return scipy.sparse.csc_array((np.zeros(len(rows)), (rows % m).astype(np.int32), indptr), shape=(m, ncol))


def _primal(raw) -> np.ndarray:
    """The solver's primal vector ``x`` (Clarabel's result)."""
    x = getattr(raw, "x", None)
    return np.full(0, np.nan) if x is None else np.asarray(x, dtype=float)


def _status(raw) -> str:
    """The solver's status in lower case (Clarabel's ``SolverStatus``)."""
    return str(getattr(raw, "status", "unknown")).lower()


_QP_CACHE: dict[tuple[int, str], BoxQP] = {}


def box_qp(n: int, solver: str = QP_SOLVER) -> BoxQP:
    """The compiled QP for ``n`` hyperparameters.

    From a module-level cache: compiled once per process and dimension.
    """
    key = (n, solver)
    if key not in _QP_CACHE:
        _QP_CACHE[key] = BoxQP(n, solver)
    return _QP_CACHE[key]
