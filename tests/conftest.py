import pytest

import pyomo_ucav

requires_cyipopt = pytest.mark.skipif(
    not pyomo_ucav.solver_available("cyipopt"), reason="cyipopt/ASL not available: run `bash scripts/setup.sh`"
)
