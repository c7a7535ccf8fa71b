"""A small OpenMDAO driver that runs IPOPT through cyipopt, for racing dymos.

dymos normally reaches IPOPT through pyOptSparse's ``pyOptSparseDriver``; pyOptSparse
is not on PyPI, so this bench gives dymos the same thing directly: IPOPT with the
sparse total Jacobian that OpenMDAO's total coloring provides, and IPOPT's
limited-memory (L-BFGS) Hessian, as pyOptSparse's IPOPT does (OpenMDAO computes no
second derivatives). Written for this bench from OpenMDAO's ``Driver`` interface
(design-variable, constraint and objective vectors, ``_compute_totals``, the total
coloring), following the way ``ScipyOptimizeDriver`` uses it.

    p.driver = IpoptDriver(tol=1e-8)
    p.driver.declare_coloring()
    ...
    p.run_driver()
    p.driver.ipopt_iterations, p.driver.ipopt_status
"""

from __future__ import annotations

import numpy as np
from openmdao.core.driver import Driver, RecordingDebugging

try:
    import cyipopt
except ImportError:  # pragma: no cover
    cyipopt = None

__all__ = ["IpoptDriver"]

INF = 1e20  # IPOPT's "no bound"


class IpoptDriver(Driver):
    """IPOPT (cyipopt) on an OpenMDAO problem, with a sparse colored total Jacobian."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        s = self.supports
        s["optimization"] = True
        s["inequality_constraints"] = True
        s["equality_constraints"] = True
        s["two_sided_constraints"] = True
        s["linear_constraints"] = True
        s["simultaneous_derivatives"] = True
        s["total_jac_sparsity"] = True
        s["multiple_objectives"] = False
        s["integer_design_vars"] = False
        s["distributed_design_vars"] = False
        s._read_only = True
        self.opt_settings = {}
        self.ipopt_iterations = None
        self.ipopt_status = None
        self.ipopt_message = ""
        self.n_variables = None
        self.n_constraints = None
        self.iter_count = 0

    def _declare_options(self):
        self.options.declare("tol", 1e-8, desc="IPOPT tol")
        self.options.declare("max_iter", 3000, desc="IPOPT max_iter")
        self.options.declare("print_level", 0, desc="IPOPT print_level")
        self.options.declare(
            "hessian_approximation", "limited-memory", values=("limited-memory",), desc="no exact Hessian in OpenMDAO"
        )

    def _get_name(self):
        return "IpoptDriver"

    # ------------------------------------------------------------------ evaluation
    def _evaluate(self, x):
        """Run the model at the driver-scaled design vector x (once per new x)."""
        if self._x_last is not None and np.array_equal(x, self._x_last):
            return
        for name, (a, b) in self._dv_slices.items():
            self._set_design_var(name, x[a:b])
        model = self._problem().model
        with RecordingDebugging(self._get_name(), self.iter_count, self):
            self.iter_count += 1
            with model._relevance.nonlinear_active("iter"):
                self._run_solve_nonlinear()
        self._x_last = np.array(x, copy=True)
        self._f = float(np.sum(next(iter(self.get_objective_values().values()))))
        cons = self.get_constraint_values()
        self._g = (
            np.concatenate([np.atleast_1d(cons[n]).ravel() for n in self._con_names])
            if self._con_names
            else np.zeros(0)
        )
        self._jac_x = None

    def _totals(self, x):
        self._evaluate(x)
        if self._jac_x is None:
            J = self._compute_totals(of=self._obj_names + self._con_names, wrt=self._dv_names, return_format="array")
            self._grad = np.asarray(J[0, :], dtype=float).ravel()
            self._jac_vals = np.asarray(J[1:, :])[self._jrows, self._jcols]
            self._jac_x = True
        return self._grad, self._jac_vals

    # ------------------------------------------------------------------ IPOPT callbacks
    def objective(self, x):
        self._evaluate(x)
        return self._f

    def gradient(self, x):
        return self._totals(x)[0]

    def constraints(self, x):
        self._evaluate(x)
        return self._g

    def jacobian(self, x):
        return self._totals(x)[1]

    def jacobianstructure(self):
        return self._jrows, self._jcols

    def intermediate(self, alg_mod, iter_count, *args):
        self.ipopt_iterations = int(iter_count)
        return True

    # ------------------------------------------------------------------ driver
    def _sparsity(self, prob):
        """Row/col indices of the constraint Jacobian (rows after the objective)."""
        coloring = prob.get_total_coloring(self._coloring_info, run_model=False)
        n, m = self._n, self._m
        if coloring is None:  # dense
            rows, cols = np.meshgrid(np.arange(m), np.arange(n), indexing="ij")
            return rows.ravel(), cols.ravel()
        sp = coloring.get_subjac_sparsity()
        rows, cols = [], []
        for con in self._con_names:
            r0 = self._con_slices[con][0]
            for dv in self._dv_names:
                entry = sp.get(con, {}).get(dv)
                if entry is None:
                    continue
                nzr, nzc, _ = entry
                rows.append(np.asarray(nzr) + r0)
                cols.append(np.asarray(nzc) + self._dv_slices[dv][0])
        if not rows:
            return np.zeros(0, int), np.zeros(0, int)
        return np.concatenate(rows), np.concatenate(cols)

    def run(self):
        if cyipopt is None:
            raise RuntimeError("IpoptDriver needs the cyipopt module (pip install cyipopt-wheels)")
        self.result.reset()
        prob = self._problem()
        model = prob.model
        self.iter_count = 0
        self._check_for_missing_objective()
        with RecordingDebugging(self._get_name(), self.iter_count, self):
            with model._relevance.nonlinear_active("iter"):
                self._run_solve_nonlinear()
            self.iter_count += 1

        self._dv_names = list(self._designvars)
        self._obj_names = list(self._objs)
        self._con_names = list(self._cons)
        dv_vals = self.get_design_var_values()
        dvb = self._autoscaler.get_bounds_scaling("design_var")
        self._dv_slices, x0, xl, xu, i = {}, [], [], [], 0
        for name in self._dv_names:
            v = np.atleast_1d(dv_vals[name]).ravel().astype(float)
            size = v.size
            self._dv_slices[name] = (i, i + size)
            x0.append(v)
            lo, hi = dvb[name].lower, dvb[name].upper
            xl.append(np.full(size, -INF) if lo is None else np.maximum(np.broadcast_to(lo, size), -INF))
            xu.append(np.full(size, INF) if hi is None else np.minimum(np.broadcast_to(hi, size), INF))
            i += size
        self._n = i
        cons = self.get_constraint_values()
        cb = self._autoscaler.get_bounds_scaling("constraint")
        self._con_slices, gl, gu, j = {}, [], [], 0
        for name in self._con_names:
            size = np.atleast_1d(cons[name]).size
            self._con_slices[name] = (j, j + size)
            eq, lo, hi = cb[name].equals, cb[name].lower, cb[name].upper
            if eq is not None:
                lo_v = hi_v = np.broadcast_to(eq, size).astype(float)
            else:
                lo_v = np.full(size, -INF) if lo is None else np.maximum(np.broadcast_to(lo, size), -INF)
                hi_v = np.full(size, INF) if hi is None else np.minimum(np.broadcast_to(hi, size), INF)
            gl.append(lo_v)
            gu.append(hi_v)
            j += size
        self._m = j
        self._jrows, self._jcols = self._sparsity(prob)
        self._x_last = None
        x0 = np.concatenate(x0)
        xl, xu = np.concatenate(xl), np.concatenate(xu)
        gl = np.concatenate(gl) if gl else np.zeros(0)
        gu = np.concatenate(gu) if gu else np.zeros(0)
        self.n_variables, self.n_constraints = self._n, self._m

        nlp = cyipopt.Problem(n=self._n, m=self._m, problem_obj=self, lb=xl, ub=xu, cl=gl, cu=gu)
        opts = {
            "tol": self.options["tol"],
            "max_iter": self.options["max_iter"],
            "print_level": self.options["print_level"],
            "sb": "yes",
            "hessian_approximation": self.options["hessian_approximation"],
        }
        opts.update(self.opt_settings)
        for k, v in opts.items():
            nlp.add_option(k, v)
        x, info = nlp.solve(np.clip(x0, xl, xu))
        nlp.close()
        self._x_last = None
        self._evaluate(x)  # leave the model at the solution
        self.ipopt_status = int(info["status"])
        msg = info["status_msg"]
        self.ipopt_message = msg.decode() if isinstance(msg, bytes) else str(msg)
        success = self.ipopt_status in (0, 1)
        self.result.success = success
        self.fail = not success
        return not success
