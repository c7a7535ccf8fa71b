"""Rolling-horizon replanning (paper section 4.1, Figs 5-6), problem-agnostic.

The executing formation always follows a :class:`Plan`: time segments, each
a callable ``t -> {name: value}`` (an offline solution, then replanned
windows spliced over it). :class:`RollingHorizon` runs the paper's steps:

1. along the plan being executed, ask the trigger (Definition 3: a sudden
   threat, a changed target) whether an event occurs;
2. on an event, the model gives the replanning region ``[t_s, t_e]``
   (Definition 4, eqs 13-15); the region is covered by windows of length
   ``horizon`` (T) of which the first ``execution`` seconds (l) are executed;
   each window is solved by the model's ``replan`` callable under a wall-clock
   budget (the window must be ready before the formation reaches it);
3. a window that fails, or is later than its budget, is not used: the
   previous plan continues and the failure is logged. The formation is never
   left without a plan.

The model supplies ``trigger(t, plan) -> event or None``,
``region(event, t, plan) -> (t_start, t_end)`` and
``replan(event, t0, t1, state0, plan, budget, rejoin) -> WindowPlan``, where
``rejoin`` says the window ends at the region's end, so its final state must
meet the plan there. Optionally ``interrupt(t, plan, event) -> event or None``:
asked before each later window of a region, at the time its computation starts
(``t0 - budget``, not before the region's event); a new event (something else
became known) ends the region there and is handled as a trigger's, from that
time (ours: the paper's steps say nothing of an event during a region).
Optionally ``prepare(event, t0, t1, state0, plan, rejoin)``: called right
after a window is decided, for the next window of the region, with the plan
as it now stands (so ``state0`` is the state that window will start from). The
model may build that window's problem ahead (its structure, transcription, NLP)
so that the window's own computation is only the solve: the preparation and
feedback phases of real-time iteration (Diehl, Bock, Schloeder 2005, SIAM J.
Control Optim. 43(5)). It runs in the slack of the window before
(``budget - wall``); time it takes past that slack delays the next window's
computation and counts against that window's budget (``ReplanRecord.waited``).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

logger = logging.getLogger("pyomo_ucav")

__all__ = ["Plan", "WindowPlan", "ReplanRecord", "HorizonResult", "RollingHorizon"]


@dataclass
class WindowPlan:
    """What a replan returns: ``ok``, the trajectory callable and diagnostics."""

    ok: bool
    evaluate: Callable[[np.ndarray], dict] | None
    status: str = ""
    objective: float = float("nan")
    iterations: int | None = None
    info: dict = field(default_factory=dict)
    reason: str = ""  # why a plan that is not ``ok`` is not (default: the solver status)
    meshes: int | None = None  # mesh iterations it took (hp)
    # the plan may continue past the window's end (e.g. holding course): it is spliced on
    # [t0, valid_until), so a later window that is not used leaves no gap in the plan
    valid_until: float | None = None


class Plan:
    """A trajectory made of time segments; later splices override earlier ones."""

    def __init__(self, t0: float, t1: float, evaluate: Callable, label: str = "offline"):
        self.segments = [(float(t0), float(t1), evaluate, label)]

    def splice(self, t0: float, t1: float, evaluate: Callable, label: str) -> None:
        """Use ``evaluate`` on ``[t0, t1)`` from now on."""
        self.segments.append((float(t0), float(t1), evaluate, label))

    def label_at(self, t: float) -> str:
        for a, b, _, lab in reversed(self.segments):
            if a <= t < b or (t == b == self.end):
                return lab
        raise ValueError("time %g outside the plan [%g, %g]" % (t, self.start, self.end))

    @property
    def start(self) -> float:
        return self.segments[0][0]

    @property
    def end(self) -> float:
        return self.segments[0][1]

    def __call__(self, t) -> dict:
        """Values at times ``t`` (array), each time from the newest segment covering it."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out: dict = {}
        owner = np.full(t.shape, -1)
        for i, (a, b, _, _) in enumerate(self.segments):
            owner[(t >= a) & ((t < b) | (t == b) & (b == self.end))] = i
        if np.any(owner < 0):
            raise ValueError("times outside the plan [%g, %g]" % (self.start, self.end))
        for i in np.unique(owner):
            sel = owner == i
            vals = self.segments[i][2](t[sel])
            for k, v in vals.items():
                out.setdefault(k, np.full(t.shape, np.nan))[sel] = v
        return out


@dataclass
class ReplanRecord:
    """One window: when, what, and whether it was used."""

    event: Any
    t0: float
    t1: float
    executed_until: float
    status: str
    accepted: bool
    wall_time: float
    budget: float
    iterations: int | None
    objective: float
    reason: str = ""
    meshes: int | None = None
    # seconds of the model's ``prepare`` for this window, run after the window before it
    prepare_time: float = 0.0
    # seconds this window's computation started late: the preparation ran past the slack of
    # the window before (``wall_time + waited`` is judged against the budget)
    waited: float = 0.0


@dataclass
class HorizonResult:
    plan: Plan
    records: list
    events: list

    @property
    def failures(self) -> list:
        return [r for r in self.records if not r.accepted]


class RollingHorizon:
    """Rolling-horizon replanning loop (paper section 4.1.1 and 4.1.2).

    Parameters
    ----------
    plan : the offline :class:`Plan` the formation starts with.
    trigger, region, replan : the model's callables (module docstring).
    horizon : rolling time domain length T (paper: 15 s).
    execution : executed length l of each window (paper: 10 s).
    budget : wall-clock seconds a window may take; default ``execution``
        (the next window must be ready before the current one is executed).
        The first window of a region may take until the formation reaches its
        start, ``max(budget, t_start - t_event)``.
    check_every : spacing of the trigger checks along the plan.
    verbose : print one line per replan.
    interrupt : the model's callable (module docstring), or None: a region's
        windows then all belong to the event that started it.
    prepare : the model's callable (module docstring), or None: every window
        is computed from nothing.
    """

    def __init__(
        self,
        plan: Plan,
        trigger,
        region,
        replan,
        horizon: float = 15.0,
        execution: float = 10.0,
        budget: float | None = None,
        check_every: float = 1.0,
        verbose: bool = True,
        interrupt=None,
        prepare=None,
    ):
        if not 0 < execution <= horizon:
            raise ValueError("need 0 < execution (%g) <= horizon (%g)" % (execution, horizon))
        self.plan, self.trigger, self.region, self.replan = plan, trigger, region, replan
        self.interrupt, self.prepare = interrupt, prepare
        self.horizon, self.execution = float(horizon), float(execution)
        self.budget = float(execution if budget is None else budget)
        self.check_every = float(check_every)
        self.verbose = verbose

    def run(self, t_end: float | None = None) -> HorizonResult:
        """Execute the plan to ``t_end`` (default: its end), replanning on events."""
        t_end = self.plan.end if t_end is None else float(t_end)
        records, events = [], []
        t = self.plan.start
        if self.verbose:
            print(
                "%8s %8s %8s %-22s %-12s %6s %6s %8s %8s %8s %s"
                % (
                    "t0 [s]",
                    "t1 [s]",
                    "exec to",
                    "trigger",
                    "status",
                    "meshes",
                    "iter",
                    "wall s",
                    "prep s",
                    "budget",
                    "used",
                )
            )
        pending = None  # an event that ended the region before it
        while t < t_end:
            event, pending = (pending, None) if pending is not None else (self.trigger(t, self.plan), None)
            if event is None:
                t = min(t + self.check_every, t_end)
                continue
            events.append((t, event))
            t_s, t_e = self.region(event, t, self.plan)
            t_s, t_e = max(t_s, t), min(t_e, t_end)
            logger.info("event %r at t=%.2f: replanning region [%.2f, %.2f]", event, t, t_s, t_e)
            w0 = t_s
            prepared, ready_at = 0.0, None  # the preparation of this window, when it ended
            while w0 < t_e - 1e-9:
                w1, ex = self._span(w0, t_e)
                # the first window is computed while the formation flies from the event to
                # the region's start (eq 14 puts that start tau_0 ahead); the others while
                # the window before them is flown: l
                budget = max(self.budget, w0 - t) if w0 == t_s else self.budget
                now = max(w0 - budget, t)  # when this window's computation starts
                if w0 > t_s and self.interrupt is not None:
                    pending = self.interrupt(now, self.plan, event)
                    if pending is not None:  # something new: a region of its own from now on
                        logger.info("event %r at t=%.2f ends the region of %r", pending, now, event)
                        break
                waited = 0.0 if ready_at is None else max(ready_at - now, 0.0)
                rec = self._window(event, w0, w1, ex, w1 >= t_e, budget, prepared, waited)
                records.append(rec)
                w0 = ex
                prepared, ready_at = 0.0, None
                if self.prepare is not None and w0 < t_e - 1e-9:
                    nw1, _ = self._span(w0, t_e)
                    start = time.perf_counter()
                    try:
                        self.prepare(event, w0, nw1, self.plan(w0), self.plan, nw1 >= t_e)
                    except Exception:  # a failed preparation only means the window is built from nothing
                        logger.exception("preparing the window [%.2f, %.2f] raised", w0, nw1)
                    prepared = time.perf_counter() - start
                    ready_at = now + rec.waited + rec.wall_time + prepared
            t = now if pending is not None else max(t_e, t + self.check_every)
        return HorizonResult(self.plan, records, events)

    def _span(self, w0: float, t_e: float) -> tuple[float, float]:
        """``(t1, executed until)`` of the window starting at ``w0`` in a region ending at
        ``t_e``: the last window ends on the region's end and rejoins the plan there; a
        remainder shorter than T - l is folded into the window before it (a last window of
        a few seconds cannot get back onto the plan)."""
        w1 = min(w0 + self.horizon, t_e)
        if 0.0 < t_e - w1 < self.horizon - self.execution:
            w1 = t_e
        return w1, (w1 if w1 >= t_e else w0 + self.execution)

    def _window(self, event, t0, t1, executed_until, rejoin, budget=None, prepared=0.0, waited=0.0) -> ReplanRecord:
        budget = self.budget if budget is None else budget
        state0 = self.plan(t0)
        start = time.perf_counter()
        try:
            out = self.replan(event, t0, t1, state0, self.plan, budget, rejoin)
            reason = "" if out.ok else (out.reason or "solver status %s" % out.status)
        except Exception as err:  # a failed replan must not stop the formation
            logger.exception("replan of [%.2f, %.2f] raised", t0, t1)
            out, reason = WindowPlan(False, None, status="error"), "%s: %s" % (type(err).__name__, err)
        wall = time.perf_counter() - start
        late = wall + waited > budget
        accepted = out.ok and not late
        if late and out.ok:
            reason = "late: %.2f s > budget %.2f s" % (wall, budget)
            if waited:
                reason = "late: %.2f s + %.2f s waiting for its preparation > budget %.2f s" % (wall, waited, budget)
        if accepted:
            # the whole window is the plan until the next window replaces its tail
            end = t1 if out.valid_until is None else min(max(t1, out.valid_until), self.plan.end)
            self.plan.splice(t0, end, out.evaluate, "replan@%.1f" % t0)
        else:
            logger.warning("replan [%.2f, %.2f] not used (%s): previous plan continues", t0, t1, reason)
        rec = ReplanRecord(
            event,
            t0,
            t1,
            executed_until,
            out.status,
            accepted,
            wall,
            budget,
            out.iterations,
            out.objective,
            reason,
            out.meshes,
            prepared,
            waited,
        )
        if self.verbose:
            print(
                "%8.2f %8.2f %8.2f %-22s %-12s %6s %6s %8.3f %8.3f %8.2f %s"
                % (
                    t0,
                    t1,
                    executed_until,
                    _short(event),
                    out.status,
                    "-" if out.meshes is None else out.meshes,
                    out.iterations,
                    wall,
                    prepared,
                    budget,
                    "yes" if accepted else "NO: " + reason,
                ),
                flush=True,
            )
        return rec


def _short(event, width=22) -> str:
    """The trigger of a window, as one short column."""
    text = str(event)
    return text if len(text) <= width else text[: width - 1] + "~"
