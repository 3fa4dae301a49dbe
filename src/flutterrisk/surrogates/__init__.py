"""Surrogates of the flutter chain that keep mechanism switching (ROADMAP step 7).

- :class:`FlutterGPRegressor`: GP of flutter speed with input/output scaling, an
  anisotropic kernel and a learned linear dimension reduction;
- :class:`MinOfExpertsGP`: one GP per mechanism, ``V_f = min_k V_k``;
- :class:`MixtureOfExpertsGP`: classifier of the critical mechanism + one GP per class;
- :class:`PopulationMinOfNormals`: predictive population distribution of the min of
  experts, a :class:`~flutterrisk.reliability.distributions.FlutterSpeedDistribution`;
- :mod:`flutterrisk.surrogates.data`: run store -> ``X, y, classes``;
- :mod:`flutterrisk.surrogates.active`: kriging-based active learning of a POF;
- :mod:`flutterrisk.surrogates.active_chain`: that on the direct chain, every solve in
  a run store (``flutterrisk surrogate active``);
- :mod:`flutterrisk.surrogates.pytensor_gp`: a trained GP as PyTensor expressions;
- :mod:`flutterrisk.surrogates.plots`: validation figures against held-out direct
  solves (``flutterrisk surrogate validate NAME RUNS --plot DIR``).
"""

from flutterrisk.surrogates._common import OutOfDomainWarning
from flutterrisk.surrogates.experts import MinOfExpertsGP, MixtureOfExpertsGP
from flutterrisk.surrogates.gp import FlutterGPRegressor
from flutterrisk.surrogates.predictive import PopulationMinOfNormals, clark_min_moments

__all__ = [
    "FlutterGPRegressor",
    "MinOfExpertsGP",
    "MixtureOfExpertsGP",
    "OutOfDomainWarning",
    "PopulationMinOfNormals",
    "clark_min_moments",
]
