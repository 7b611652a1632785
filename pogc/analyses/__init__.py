"""Analyses of a compiled model: operating points and linearisations, sweeps, Monte Carlo and fits.

`operating` solves for equilibria and linearises at them; `studies` runs a model many times (a process
pool or Dask) and calibrates it against measured data.  It imports `pogc.running` and below.
"""
