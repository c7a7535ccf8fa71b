"""The F-4 fits of ``models/benchmarks/min_time_climb.py`` for the peers that write their own
expressions: pycollo (sympy) and mpopt (CasADi).

Our model's fits (:func:`models.benchmarks.min_time_climb.fits`) are closed forms of
``models/benchmarks/_interp.py``: a cubic RBF with linear tail for the thrust and cubic
splines in truncated-power form for C_La, C_D0, eta, rho and a, with |u| regularised as
sqrt(u^2 + delta^2). This module carries their coefficients to the peers' environments and
rebuilds the same expressions there with the peer's own ``sqrt``:

* ``python bench/peers/f4_fits.py --write`` (in an environment with our package, e.g. the
  project's ``.venv`` or ``bench/peers/.venv``) computes the coefficients from the tables
  in ``models/data/f4`` exactly as our model does (it reads them from ``fits()``) and writes
  ``bench/peers/f4_fits.json`` (floats in full precision), with the SHA-1 of the files they
  come from; :func:`load` refuses a JSON whose sources have changed since. The peers read
  only the JSON (json + numpy), so their script time does not include Pyomo or SciPy.
* :func:`closed_forms` rebuilds the functions for floats, sympy or CasADi: the same
  Horner cubic, the same knot terms ``c2 u sqrt(u^2 + d^2) + c3 (u^2 + d^2)^(3/2)``, the
  same RBF sum ``w_i (|x - x_i|^2 + d^2)**1.5`` in (M/1.8, h/70).
* ``python bench/peers/f4_fits.py --check`` (in ``bench/peers/.venv`` for pycollo, in
  ``bench/peers/.venv312`` for mpopt) evaluates the right-hand sides of the peers' problems
  -- through the peer's own processing: pycollo's sympy -> CasADi conversion after
  ``initialise()``, mpopt's ``ocp.dynamics`` on CasADi symbols -- and of our Pyomo model
  (``pyomo.environ.value`` of its ODE expressions) at random (state, control) points and
  prints the largest relative difference; it fails above 1e-10.

Units are our model's: h in kft, v in kft/s, gamma and alpha in rad, mass = m/m0, forces in
units of W0, time in s (the peers' time is not normalised: their right-hand sides are ours
divided by tf).
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from pathlib import Path
from types import SimpleNamespace

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
JSON = HERE / "f4_fits.json"
#: the files the coefficients and constants come from
SOURCES = (
    "models/benchmarks/_interp.py",
    "models/benchmarks/min_time_climb.py",
    "models/data/f4/aero_bryson1969.csv",
    "models/data/f4/thrust_bryson1969_raw_klbf.csv",
    "models/data/f4/us1976_gpops2_table_si.csv",
    "models/data/f4/vehicle_and_bc.csv",
)
SPLINES = ("cla", "cd0", "eta", "rho", "sound")
RTOL = 1e-10


def _digests():
    return {p: hashlib.sha1((ROOT / p).read_bytes()).hexdigest() for p in SOURCES}


def export(path=JSON):
    """Write the coefficients of our model's fits (needs our package: Pyomo, SciPy)."""
    import inspect

    sys.path.insert(0, str(ROOT))
    from models.benchmarks import min_time_climb as mtc
    from models.benchmarks._interp import SmoothRBF, SmoothSpline

    f = mtc.fits()
    rbf = inspect.getclosurevars(f.thrust).nonlocals["thrust_rbf"]
    assert isinstance(rbf, SmoothRBF)
    doc = {
        "sources_sha1": _digests(),
        "constants": {"S": f.S, "isp": f.isp, "w0": f.w0, "g0": f.g0},
        "bounds": {
            "H0": mtc.H0,
            "V0": mtc.V0,
            "HF": mtc.HF,
            "VF": mtc.VF,
            "H_MAX": mtc.H_MAX,
            "V_MIN": mtc.V_MIN,
            "V_MAX": mtc.V_MAX,
            "GAMMA_MAX": mtc.GAMMA_MAX,
            "ALPHA_MAX": mtc.ALPHA_MAX,
            "MASS_MIN": 10.0 * f.g0 / f.w0,
            "MASS_MAX": 45000.0 / f.w0,
            "TF_BOUNDS": list(mtc.TF_BOUNDS),
            "TF_GUESS": mtc.TF_GUESS,
        },
        "splines": {},
        "thrust": {
            "scale": [1.8, 70.0],  # the RBF's arguments: (M / 1.8, h / 70 kft), as fits()
            "delta2": rbf.delta2,
            "tail": [float(c) for c in rbf.tail],
            "nodes": [[float(x) for x in node] for node in rbf.nodes],
            "weights": [float(w) for w in rbf.weights],
        },
    }
    for name in SPLINES:
        s = getattr(f, name)
        assert isinstance(s, SmoothSpline)
        doc["splines"][name] = {
            "delta2": s.delta2,
            "poly": [float(c) for c in s.poly],
            "terms": [[float(xk), float(c2), float(c3)] for xk, c2, c3 in s.terms],
        }
    # the thrust's scaling as fits() applies it
    assert abs(f.thrust(0.9, 35.0) - rbf(0.9 / 1.8, 35.0 / 70.0)) == 0.0
    Path(path).write_text(json.dumps(doc, indent=1) + "\n")
    return doc


def load(path=JSON):
    """The coefficients; an error if the files they come from changed since ``--write``."""
    doc = json.loads(Path(path).read_text())
    stale = [p for p, d in _digests().items() if doc["sources_sha1"].get(p) != d]
    if stale:
        raise RuntimeError(
            "%s is older than %s: run `python bench/peers/f4_fits.py --write` in an environment "
            "with pyomo_ucav" % (Path(path).name, ", ".join(stale))
        )
    return doc


def _spline(d, sqrt, num):
    a = [num(c) for c in d["poly"]]
    terms = [(num(xk), num(c2), num(c3)) for xk, c2, c3 in d["terms"]]
    delta2 = num(d["delta2"])

    def s(x):
        out = a[0] + x * (a[1] + x * (a[2] + x * a[3]))
        for xk, c2, c3 in terms:
            u = x - xk
            root = sqrt(u**2 + delta2)
            if c2:
                out = out + c2 * u * root
            out = out + c3 * root**3
        return out

    return s


def _rbf(d, num):
    tail = [num(c) for c in d["tail"]]
    nodes = [[num(x) for x in node] for node in d["nodes"]]
    weights = [num(w) for w in d["weights"]]
    delta2 = num(d["delta2"])
    s1, s2 = (num(s) for s in d["scale"])

    def thrust(mach, h):
        x = (mach / s1, h / s2)
        out = tail[0] + (tail[1] * x[0] + tail[2] * x[1])  # _interp's order of the sums
        for node, w in zip(nodes, weights):
            r2 = (x[0] - node[0]) ** 2 + (x[1] - node[1]) ** 2
            out = out + w * (r2 + delta2) ** 1.5
        return out

    return thrust


def closed_forms(sqrt=math.sqrt, num=float, path=JSON):
    """Our fits as functions of the backend's expressions: ``thrust(M, h)`` [klbf],
    ``cla``, ``cd0``, ``eta`` (of M), ``rho(h)`` [slug/ft^3 * 1000], ``sound(h)`` [kft/s];
    ``sqrt`` is the backend's (``sympy.sqrt``, ``casadi.sqrt``), ``num`` makes its constants
    (sympy: ``sympy.Float(c, 20)``, so that printing them for CasADi keeps every digit).
    Also the constants (``S``, ``isp``, ``w0``, ``g0``) and ``bounds`` of the problem."""
    doc = load(path)
    fits = {name: _spline(doc["splines"][name], sqrt, num) for name in SPLINES}
    return SimpleNamespace(
        thrust=_rbf(doc["thrust"], num), bounds=SimpleNamespace(**doc["bounds"]), **doc["constants"], **fits
    )


def rhs(f, h, v, gamma, mass, alpha, sin, cos):
    """The right-hand sides (dh/dt, dv/dt, dgamma/dt, dmass/dt) per second, written as our
    model writes them (``min_time_climb._rhs`` without its factor tf), with the fits ``f``
    of :func:`closed_forms`."""
    g = f.g0 / 1000.0  # kft/s^2
    mach = v / f.sound(h)
    qs = 0.5e3 * f.rho(h) * v**2 * f.S / f.w0
    cla = f.cla(mach)
    lift = qs * cla * alpha
    drag = qs * (f.cd0(mach) + f.eta(mach) * cla * alpha**2)
    thrust = 1000.0 * f.thrust(mach, h) / f.w0
    return (
        v * sin(gamma),
        g * ((thrust * cos(alpha) - drag) / mass - sin(gamma)),
        g / v * ((thrust * sin(alpha) + lift) / mass - cos(gamma)),
        -thrust / f.isp,
    )


# ---------------------------------------------------------------- the check
def points(n=20, seed=0):
    """Random (h, v, gamma, mass, alpha) over the problem's box (v from 0.1 kft/s: M 0.1-2)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    lo = np.array([0.0, 0.1, -math.radians(40.0), 0.6, -math.radians(45.0)])
    hi = np.array([69.0, 2.0, math.radians(40.0), 1.0, math.radians(45.0)])
    return lo + (hi - lo) * rng.random((n, 5))


def ours(pts):
    """Our Pyomo model's ODE right-hand sides (per second) at ``pts``, by ``pyomo.environ.value``."""
    sys.path.insert(0, str(ROOT))
    import pyomo.environ as pe

    from models.benchmarks import min_time_climb as mtc

    m = mtc.build()
    t = 1.0  # the model's final point: not fixed
    m.tf.set_value(1.0, skip_validation=True)  # the ODEs are d/d(time/tf) = tf * rhs: tf = 1 gives rhs per second
    rows = []
    for h, v, gamma, mass, alpha in pts:
        for var, x in ((m.h, h), (m.v, v), (m.gamma, gamma), (m.mass, mass), (m.alpha, alpha)):
            var[t].set_value(float(x))
        rows.append([pe.value(e) for e in mtc._rhs(m, t).values()])
    return rows


def compare(name, peer_rows, our_rows):
    """Largest relative difference per right-hand side; printed; True if all within RTOL."""
    import numpy as np

    a, b = np.asarray(peer_rows, float), np.asarray(our_rows, float)
    rel = np.abs(a - b) / np.abs(b)
    worst = rel.max(axis=0)
    print(
        "%s: %d points, max relative difference to ours: dh %.1e, dv %.1e, dgamma %.1e, dmass %.1e"
        % (name, len(b), *worst)
    )
    return bool(worst.max() <= RTOL)


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="write f4_fits.json from our model's fits")
    ap.add_argument("--check", action="store_true", help="the peers' right-hand sides against ours")
    ap.add_argument("-n", type=int, default=20)
    args = ap.parse_args(argv)
    if args.write:
        export()
        print("written", JSON)
    if not args.check:
        return 0
    sys.path[:0] = [str(ROOT), str(HERE)]
    pts = points(args.n)
    ref = ours(pts)
    import numpy as np

    f = closed_forms()
    ok = compare("f4_fits (floats)", [rhs(f, *p, math.sin, math.cos) for p in pts], ref)
    checked = 0
    for mod in ("pycollo_problems", "mpopt_problems"):
        try:
            peer = __import__(mod)
        except ImportError as exc:
            print("%s: not in this environment (%s)" % (mod, exc))
            continue
        ok = compare(mod, np.asarray(peer.min_time_climb_rhs(pts)), ref) and ok
        checked += 1
    print("all within %.0e" % RTOL if ok else "FAILED: above %.0e" % RTOL)
    return 0 if ok and checked else 1


if __name__ == "__main__":
    sys.exit(main())
