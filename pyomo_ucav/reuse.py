"""Build once, solve many: a discretised model and its NLP kept for problems that change only data.

A rolling-horizon planner solves the same problem again and again on the same
mesh with other data: another initial state, other window times, another
reference to rejoin. Rebuilding the Pyomo model, transforming it and writing
its NL file each time costs more than IPOPT (bench/results_online.md). Here
the NLP is written once and its *data* are updated in place between solves.

What counts as data: **fixed variables and variable bounds**. A model whose
data change between solves writes them as Vars (fixed to the datum, or with
the datum as a bound), not as Python numbers or mutable Params in its
expressions. :class:`ReusableNLP` writes the NL file with every fixed
variable of the model unfixed, so each one is an NLP variable; before each
solve it reads the bounds of every NLP variable from the model (a fixed one
gets ``lb = ub = value``, which IPOPT's default ``fixed_variable_treatment =
make_parameter`` takes out of the problem, as the NL writer would have
done) and the start point from the model's values. The expressions, the
constraint bounds and the sparsity are those of the first build.

What the model must not change after the build (checked by :meth:`refresh`,
which raises :class:`StaleNLP`): the set of active constraints and the
objective, and the value of any mutable Param (written into the NL file as a
number).

:class:`ModelCache` keeps such models by ``(key, mesh)`` for :func:`solve_hp`
(argument ``reuse``, a :class:`Reuse`): ``key`` names the problem's structure
(what is built, as opposed to the data), ``update(model)`` writes the current
data into a discretised model, fresh or kept. A cache hit resets every
variable to its value after the build and transformation, then calls
``update``, so a kept model is the model a fresh build with the same data
would give. The error estimate's constraint templates
(:mod:`pyomo_ucav.residuals`) are kept by ``key``.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Callable, Hashable

import logging

import numpy as np
from pyomo.core import Constraint, Objective, Param, Var

logger = logging.getLogger("pyomo_ucav")

__all__ = ["ReusableNLP", "ReusableTemplateNLP", "ModelCache", "Reuse", "StaleNLP", "mesh_signature"]


class StaleNLP(RuntimeError):
    """The model changed in a way an NLP written once cannot follow."""


def _fixed_vars(model):
    return [v for v in model.component_data_objects(Var, descend_into=True) if v.fixed]


def _mutable_params(model):
    out = []
    for p in model.component_objects(Param, descend_into=True):
        if p.mutable:
            out.extend(p.values())
    return out


class ReusableNLP:
    """A PyNumero ``PyomoNLP`` of ``model`` written once, its bounds and start read from the model.

    ``reduced`` is the :class:`~pyomo_ucav.elimination.EliminatedNLP` IPOPT
    solves: without the variables fixed at the build (the data) and, with
    ``eliminate``, the collocation rows' derivative variables (what
    :func:`pyomo_ucav.solve` solves by default), so that it has the size of a
    fresh build's NLP. A data variable unfixed later stays in it, bounded.
    The object answers the part of PyNumero's NLP interface that ``CyIpoptNLP``
    and :func:`pyomo_ucav.solve` use, delegating everything else to the
    ``PyomoNLP``.
    """

    def __init__(self, model, eliminate: bool = True):
        from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

        fixed = _fixed_vars(model)
        for v in fixed:
            v.unfix()
        try:
            self._nlp = PyomoNLP(model)
        finally:
            for v in fixed:
                v.fix()
        self.model = model
        self.variables = self._nlp.get_pyomo_variables()
        self.constraints = self._nlp.get_pyomo_constraints()
        self.objective = self._nlp.get_pyomo_objective()
        self._params = [(p, p.value) for p in _mutable_params(model)]
        self._lb = np.array(self._nlp.primals_lb(), dtype=float)
        self._ub = np.array(self._nlp.primals_ub(), dtype=float)
        self._x0 = np.array(self._nlp.init_primals(), dtype=float)
        self.eliminate = bool(eliminate)
        # the data: variables fixed at the build leave the NLP IPOPT sees (their values enter
        # the affine map of EliminatedNLP), so its size is a fresh build's
        self._data = np.flatnonzero([v.fixed for v in self.variables])
        self._held = None  # the data indices the reduced NLP was built for
        self.reduced = None
        self.refresh()

    # -- data in place ---------------------------------------------------------------
    def refresh(self):
        """Read bounds (fixed: ``lb = ub = value``) and start values of every NLP variable
        from the model; :class:`StaleNLP` if the model's structure changed since the build."""
        if not self.objective.active or any(not c.active for c in self.constraints):
            raise StaleNLP(
                "ReusableNLP: a constraint or the objective of %r was deactivated "
                "after its NLP was written; build a new one" % self.model.name
            )
        n_active = sum(1 for _ in self.model.component_data_objects(Constraint, active=True, descend_into=True))
        if (
            n_active != len(self.constraints)
            or sum(1 for _ in self.model.component_data_objects(Objective, active=True, descend_into=True)) != 1
        ):
            raise StaleNLP(
                "ReusableNLP: %r has %d active constraints, its NLP %d; build a new "
                "one" % (self.model.name, n_active, len(self.constraints))
            )
        for p, v in self._params:
            if p.value != v:
                raise StaleNLP(
                    "ReusableNLP: mutable Param %s changed (%r -> %r): it was written "
                    "into the NL file as a number; write data as fixed Vars" % (p.name, v, p.value)
                )
        rows = [(v.value, v.fixed, v.lb, v.ub) for v in self.variables]
        if any(r[0] is None and r[1] for r in rows):
            bad = next(v.name for v, r in zip(self.variables, rows) if r[0] is None and r[1])
            raise StaleNLP("ReusableNLP: %s is fixed without a value" % bad)
        val, fixed, lb, ub = (np.array(c, dtype=float) for c in zip(*rows))  # None -> nan
        fixed = fixed.astype(bool)
        known = ~np.isnan(val)
        self._x0[known] = val[known]
        self._lb[:] = np.where(fixed, val, np.where(np.isnan(lb), -np.inf, lb))
        self._ub[:] = np.where(fixed, val, np.where(np.isnan(ub), np.inf, ub))
        if np.any(self._ub < self._lb):
            bad = [self.variables[i].name for i in np.flatnonzero(self._ub < self._lb)[:5]]
            raise ValueError("ReusableNLP: lower bound above upper bound for %s" % ", ".join(bad))
        # data still fixed (one unfixed since the build stays in the NLP with its bounds)
        held = self._data[fixed[self._data]]
        if self._held is None or not np.array_equal(held, self._held):
            from .solver import eliminated_nlp

            reduced = eliminated_nlp(self, self.model, fixed=held, collocation=self.eliminate)
            self.reduced = None if reduced is self else reduced
            self._held = held
        if self.reduced is not None:
            self.reduced.set_fixed(self._x0[held])
        return self

    # -- the NLP interface ------------------------------------------------------------
    def primals_lb(self):
        return self._lb

    def primals_ub(self):
        return self._ub

    def init_primals(self):
        return self._x0

    def get_pyomo_variables(self):
        return self.variables

    def get_pyomo_constraints(self):
        return self.constraints

    def __getattr__(self, name):  # everything else: the PyomoNLP written at the build
        return getattr(self.__dict__["_nlp"], name)


class ReusableTemplateNLP:
    """A :class:`~pyomo_ucav.templatenlp.TemplateNLP` of ``model`` kept for solves with
    other data: no NL file at all. Fixed variables and mutable parameters are its
    constants, read again (with the bounds and the start) by :meth:`refresh`;
    ``reduced`` is the :class:`~pyomo_ucav.elimination.EliminatedNLP` IPOPT solves
    (with ``eliminate``), its offset recomputed from the new constants. What the
    constants cannot follow (a datum freed, a row deactivated or added) makes
    :meth:`refresh` assemble the NLP again from the templates (logged; ``rebuilds``
    counts it): no file is written either way."""

    def __init__(self, model, templates=None, eliminate: bool = True):
        self.model = model
        self.eliminate = bool(eliminate)
        self.rebuilds = 0
        self._templates = templates
        self._build()

    def _build(self):
        from .solver import eliminated_nlp
        from .templatenlp import TemplateNLP

        self._nlp = TemplateNLP(self.model, self._templates)
        self._templates = self._nlp.templates
        reduced = eliminated_nlp(self._nlp, self.model, collocation=self.eliminate)
        self.reduced = None if reduced is self._nlp else reduced

    def refresh(self):
        """The NLP with the model's data, bounds and start now (read again even at the first
        solve: a model built ahead gets its start and data after the build)."""
        why = self._nlp.stale()
        if why is not None:
            logger.info("ReusableTemplateNLP of %r: %s; assembled again", self.model.name, why)
            self.rebuilds += 1
            self._build()
            return self._nlp
        self._nlp.refresh()
        if self.reduced is not None:
            self.reduced.refresh_offset()
        return self._nlp


def mesh_signature(meshes) -> tuple:
    """A hashable form of ``{set name: Mesh}``: names, breakpoints and degrees."""
    return tuple(
        sorted(
            (name, tuple(float(b) for b in m.breakpoints), tuple(int(d) for d in m.degrees))
            for name, m in dict(meshes).items()
        )
    )


class _Entry:
    """One kept model: its variables' values after the build, and its NLP (written on first use)."""

    def __init__(self, model):
        self.model = model
        self._vars = list(model.component_data_objects(Var, descend_into=True))
        self._values = [(v.value, v.fixed) for v in self._vars]
        self._nlp = None

    def reset(self):
        for v, (val, fixed) in zip(self._vars, self._values):
            v.set_value(val, skip_validation=True)
            if fixed != v.fixed:
                v.fix() if fixed else v.unfix()

    def nlp(self, eliminate=True, templates=None):
        """The kept NLP (built on first use): from ``templates`` where the model allows
        (:class:`ReusableTemplateNLP`), else an NL file written once (:class:`ReusableNLP`)."""
        if self._nlp is None or self._nlp.eliminate != bool(eliminate):
            self._nlp = None
            if templates:
                from .templatenlp import NotCompilable

                try:
                    self._nlp = ReusableTemplateNLP(self.model, templates, eliminate)
                except NotCompilable as err:
                    logger.info(
                        "kept model %r: no template NLP (%s); its NL file is written once", self.model.name, err
                    )
            if self._nlp is None:
                self._nlp = ReusableNLP(self.model, eliminate=eliminate)
        return self._nlp  # pyomo_ucav.solve refreshes it from the model


class ModelCache:
    """Discretised models and their NLPs by ``(key, mesh signature)``, least recently used out.

    ``size``: how many models are kept (each holds its Pyomo model and NLP).
    ``hits`` / ``misses`` count lookups.
    """

    def __init__(self, size: int = 8):
        self.size = int(size)
        self._entries: OrderedDict = OrderedDict()
        self.templates: dict = {}
        self.hits = 0
        self.misses = 0

    def get(self, key, meshes):
        full = (key, mesh_signature(meshes))
        entry = self._entries.get(full)
        if entry is None:
            self.misses += 1
            return None
        self._entries.move_to_end(full)
        self.hits += 1
        return entry

    def holds(self, key, meshes) -> bool:
        """Whether a model of ``(key, meshes)`` is kept (not counted as a lookup)."""
        return (key, mesh_signature(meshes)) in self._entries

    def put(self, key, meshes, model) -> _Entry:
        entry = _Entry(model)
        self._entries[(key, mesh_signature(meshes))] = entry
        while len(self._entries) > self.size:
            self._entries.popitem(last=False)
        return entry

    def __len__(self):
        return len(self._entries)


@dataclass
class Reuse:
    """What :func:`pyomo_ucav.solve_hp` needs to solve a run on kept models.

    ``cache``: the :class:`ModelCache` shared by the runs (None: nothing is
    kept, every mesh is built and ``update`` writes its data); ``key``: a hashable
    name of this run's structure (two runs with equal keys build the same
    components; only fixed values and bounds differ); ``update(model)``: writes
    this run's data into a discretised model: a fresh one (after the
    transformation) or one kept from an earlier run.

    A kept model is the next run's to overwrite: read what a run returned
    (``HPResult.model``) before starting another run with the same cache.
    """

    cache: ModelCache | None
    key: Hashable
    update: Callable
