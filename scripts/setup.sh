#!/usr/bin/env bash
# Idempotent set-up: system packages, virtual environment, editable install,
# PyNumero's ASL library (built offline against Debian's ASL). A second run
# skips every step that is already done and takes a few seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3

need_apt=()
[ -f /usr/include/ampl-netlib-solvers/asl.h ] || need_apt+=(libamplsolver-dev)
command -v cmake >/dev/null 2>&1 || need_apt+=(cmake)
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "[setup] apt-get install ${need_apt[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq "${need_apt[@]}"
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating $VENV"
  "$PY" -m venv "$VENV"
fi
stamp="$VENV/.installed-$(cat setup.cfg pyproject.toml | sha1sum | cut -c1-12)"
if [ ! -f "$stamp" ]; then
  echo "[setup] pip install -e .[dev,ripopt,studies]"
  "$VENV/bin/python" -m pip install -q --upgrade pip
  "$VENV/bin/python" -m pip install -q -e ".[dev,ripopt,studies]"
  rm -f "$VENV"/.installed-*; touch "$stamp"
fi

if ! "$VENV/bin/python" -c "import sys; from pyomo.contrib.pynumero.asl import AmplInterface; sys.exit(0 if AmplInterface.available() else 1)" 2>/dev/null; then
  echo "[setup] building PyNumero's ASL library against Debian's ASL"
  "$VENV/bin/python" - <<'PYEOF'
from pyomo.contrib.pynumero.build import build_pynumero
build_pynumero(user_args=['-DASL_INCLUDE_DIR=/usr/include/ampl-netlib-solvers',
                          '-DASL_LIBRARY=/usr/lib/x86_64-linux-gnu/libamplsolver.so'])
PYEOF
fi
"$VENV/bin/python" -c "import pyomo.environ as pe; assert pe.SolverFactory('cyipopt').available(), 'cyipopt not available'" \
  && echo "[setup] ready: $VENV (cyipopt available)"
