"""Bayesian hierarchical fleet models (PyMC) and their diagnostics.

- :mod:`flutterrisk.bayes.data`: :class:`FlightTest`, :class:`FleetRecord`,
  :class:`FleetData`, :func:`simulate_fleet_data`
- :mod:`flutterrisk.bayes.model`: :func:`build_fleet_model`, :func:`sample_fleet_model`,
  :class:`HierarchicalPriors`, :class:`FleetPosterior`
- :mod:`flutterrisk.bayes.diagnostics`: :func:`diagnose`
- :mod:`flutterrisk.bayes.grid`: :func:`grid_posterior` (brute-force check)
- :mod:`flutterrisk.bayes.pof_expr`: [E10] fleet POF in PyTensor / NumPy
- :mod:`flutterrisk.bayes.surrogate_model`: :func:`build_surrogate_fleet_model`,
  :func:`sample_surrogate_fleet_model` (a trained surrogate inside the fleet model:
  structural features, GVT frequencies, flight tests; NUTS only)
- :mod:`flutterrisk.bayes.fleet_case`: :func:`run_fleet_case` (``flutterrisk fleet``)
- :mod:`flutterrisk.bayes.life_records`: maintenance records (schema, validation,
  synthetic generator)
- :mod:`flutterrisk.bayes.life_model`: damage rates and sizes from records (known POD),
  :func:`~flutterrisk.bayes.life_model.posterior_life_pof`
- :mod:`flutterrisk.bayes.life_pod`: POD from hit/miss data, and the joint damage-process
  + POD model

PyMC is imported only when a model is built.
"""

from flutterrisk.bayes.data import FleetData, FleetRecord, FlightTest, simulate_fleet_data

__all__ = ["FleetData", "FleetRecord", "FlightTest", "simulate_fleet_data"]
