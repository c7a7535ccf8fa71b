"""Optimal-control problem builders for pyomo_ucav.

Each subpackage owns one problem family and builds *undiscretised* pyomo.dae
models; `models.ucav` is the UCAV formation model of the paper
(`shared/paper/ucav-formation-hp-pseudospectral.md`), `models/scenarios/`
holds its scenario files.
"""
