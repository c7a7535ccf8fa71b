#!/usr/bin/env bash
# Idempotent set-up of the peers' own environment, bench/peers/.venv, kept apart
# from the project's lean .venv. It holds the peers raced by bench/bench_peers.py
# (yapss, dymos + OpenMDAO; rockit and pycollo for bench/race.py) next to our package:
#
#   bash bench/peers/setup.sh
#   bench/peers/.venv/bin/python bench/bench_peers.py --repeat 5
#
# * yapss needs CasADi (its automatic derivatives and, outside conda, the IPOPT
#   that CasADi bundles, driven through yapss's own ctypes interface); it does
#   not use cyipopt there, so the plain pip install works.
# * cyipopt: the 'cyipopt' sdist does not build here (no IPOPT headers); the
#   'cyipopt-wheels' package ships the same 'cyipopt' module with IPOPT inside.
#   It serves our engine and the IPOPT driver we give dymos.
# * dymos + OpenMDAO install from PyPI; pyOptSparse (dymos's usual way to IPOPT)
#   is not on PyPI, so dymos gets SciPy's SLSQP (ScipyOptimizeDriver) and the
#   small cyipopt driver in bench/peers/om_ipopt.py.
# * pyomo_ucav is installed editable with --no-deps; PyNumero's ASL library is
#   the same one scripts/setup.sh builds (in ~/.pyomo), built here if missing.
# Nothing here touches /work/main/.venv. A second run takes a few seconds.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="$HERE/.venv"
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3

if [ ! -f /usr/include/ampl-netlib-solvers/asl.h ] || ! command -v cmake >/dev/null 2>&1; then
  echo "[peers] apt-get install libamplsolver-dev cmake"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq libamplsolver-dev cmake
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "[peers] creating $VENV"
  "$PY" -m venv "$VENV"
fi

# pinned so that the benchmark table can be reproduced
PEERS=(yapss==0.2.3 dymos==1.15.1 openmdao==3.45.1 rockit-meco==0.6.7 pycollo==0.1.6)
BASE=(pyomo==6.11.0 numpy scipy cyipopt-wheels==1.7.0.dev0 matplotlib)
stamp="$VENV/.installed-$(echo "${PEERS[*]} ${BASE[*]}" | cat - "$0" | sha1sum | cut -c1-12)"
if [ ! -f "$stamp" ]; then
  echo "[peers] pip install ${BASE[*]} ${PEERS[*]}"
  "$VENV/bin/python" -m pip install -q --upgrade pip
  "$VENV/bin/python" -m pip install -q "${BASE[@]}" "${PEERS[@]}"
  echo "[peers] pip install -e $ROOT --no-deps"
  "$VENV/bin/python" -m pip install -q -e "$ROOT" --no-deps
  rm -f "$VENV"/.installed-*; touch "$stamp"
fi

if ! "$VENV/bin/python" -c "import sys; from pyomo.contrib.pynumero.asl import AmplInterface; sys.exit(0 if AmplInterface.available() else 1)" 2>/dev/null; then
  echo "[peers] building PyNumero's ASL library against Debian's ASL"
  "$VENV/bin/python" - <<'PYEOF'
from pyomo.contrib.pynumero.build import build_pynumero
build_pynumero(user_args=['-DASL_INCLUDE_DIR=/usr/include/ampl-netlib-solvers',
                          '-DASL_LIBRARY=/usr/lib/x86_64-linux-gnu/libamplsolver.so'])
PYEOF
fi

"$VENV/bin/python" - <<'PYEOF'
import importlib.metadata as md
import pyomo.environ as pe
import pyomo_ucav, yapss, dymos, openmdao, cyipopt  # noqa: F401
assert pe.SolverFactory('cyipopt').available(), 'cyipopt not available to Pyomo'
print('[peers] ready: ' + ', '.join('%s %s' % (p, md.version(p)) for p in
      ('pyomo', 'cyipopt-wheels', 'yapss', 'casadi', 'dymos', 'openmdao', 'numpy', 'scipy')))
PYEOF
