"""The one place where the two supported Bayesian stacks differ.

- Python >= 3.12: PyMC 6.x, PyTensor 3.x, ArviZ 1.x. ``pm.sample`` returns an
  ``xarray.DataTree``; ArviZ's plots return a ``PlotCollection``; ``az.from_dict`` takes
  one mapping of groups; PyMC picks nutpie when no sampler is named and nutpie is installed.
- Python 3.11: PyMC 5.28, PyTensor 2.x, ArviZ 0.23: ``arviz.InferenceData``, plots return
  matplotlib axes, ``az.from_dict(posterior=..., ...)``, PyMC's own NUTS by default.

Everything else in the package (``idata.posterior[var]``, ``az.rhat`` / ``az.ess`` /
``az.mcse`` on a Dataset, ``to_netcdf(path, engine="h5netcdf")``, ``az.from_netcdf``) is
written once for both. Nothing here imports ArviZ or PyMC at import time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def _arviz() -> Any:
    """The ArviZ module, typed ``Any``: its two majors have different signatures, and
    mypy checks this module against whichever is installed."""
    import arviz

    return arviz


def arviz_major() -> int:
    """Major version of the installed ArviZ (0 or 1)."""
    return int(str(_arviz().__version__).split(".")[0])


#: ``pm.sample`` keyword that pins PyMC's own NUTS. PyMC 6 switches to nutpie when no
#: sampler is named (and nutpie is installed), PyMC 5 never does; naming it keeps one
#: sampler on both stacks.
PYMC_NUTS: dict[str, str] = {"nuts_sampler": "pymc"}


def nutpie_sample_kwargs(cores: int) -> dict[str, Any]:
    """Extra ``pm.sample(nuts_sampler="nutpie")`` arguments for ``cores`` threads.

    PyMC 5 does not hand ``cores`` to nutpie (which then uses every core), so it goes in
    ``nuts_sampler_kwargs``; PyMC 6 passes it itself and refuses it twice.
    """
    import pymc as pm

    if int(str(pm.__version__).split(".")[0]) >= 6:
        return {}
    return {"nuts_sampler_kwargs": {"cores": int(cores)}}


def group_dataset(idata: Any, group: str = "posterior") -> Any:
    """One group (``posterior``, ``sample_stats``, ...) as a plain ``xarray.Dataset``.

    Parameters
    ----------
    idata : arviz.InferenceData or xarray.DataTree
        Anything with the group as an attribute.
    group : str
    """
    if not hasattr(idata, group):
        raise ValueError(f"the inference data has no {group!r} group")
    ds = getattr(idata, group)
    return ds.to_dataset() if hasattr(ds, "to_dataset") else ds


def group_names(idata: Any) -> set[str]:
    """Names of the groups (``{"posterior", "sample_stats", ...}``), either stack."""
    groups = idata.groups() if callable(idata.groups) else idata.groups
    return {str(g).strip("/") for g in groups} - {""}


def from_dict(groups: Mapping[str, Mapping[str, Any]], **kw: Any) -> Any:
    """Inference data from ``{group: {variable: array (chain, draw, ...)}}``.

    Parameters
    ----------
    groups : mapping
        E.g. ``{"posterior": {...}, "sample_stats": {...}}``.
    **kw
        ``coords``, ``dims`` (passed on to ``az.from_dict``).
    """
    az = _arviz()
    if arviz_major() >= 1:
        return az.from_dict({k: dict(v) for k, v in groups.items()}, **kw)
    return az.from_dict(**{k: dict(v) for k, v in groups.items()}, **kw)


def summary(idata: Any, var_names: Sequence[str]) -> Any:
    """ArviZ's summary table, unrounded: a ``pandas.DataFrame`` indexed like ``y[fleet]``
    with at least the columns ``mean``, ``sd``, ``r_hat``, ``ess_bulk``, ``ess_tail``
    (the credible-interval columns differ: ``hdi_3%`` in 0.23, ``eti89_lb`` in 1.x)."""
    az = _arviz()
    return az.summary(idata, var_names=list(var_names), round_to="none")


def _figure_of(obj: Any) -> Any:
    """The matplotlib Figure behind an ArviZ plot result (axes array or PlotCollection)."""
    if hasattr(obj, "get_viz"):  # ArviZ 1.x PlotCollection
        fig = obj.get_viz("figure")
        return fig if hasattr(fig, "savefig") else np.asarray(fig).item()
    return np.asarray(obj).ravel()[0].figure


def trace_figure(idata: Any, var_names: Sequence[str], figsize: tuple[float, float]) -> Any:
    """Posterior density per chain beside each chain's trace, one row per variable
    (``az.plot_trace(compact=True)`` in 0.23, ``az.plot_trace_dist`` in 1.x).

    Returns
    -------
    matplotlib.figure.Figure
    """
    az = _arviz()
    if arviz_major() >= 1:
        pc = az.plot_trace_dist(idata, var_names=list(var_names), backend="matplotlib",
                                figure_kwargs={"figsize": figsize})
        return _figure_of(pc)
    return _figure_of(az.plot_trace(idata, var_names=list(var_names), compact=True,
                                    figsize=figsize))


#: what the rank figure shows on the installed ArviZ (for the report's caption)
RANK_PLOT_TEXT = {0: "Rank histograms per chain: uniform when the chains mix.",
                  1: "Fractional-rank ECDF difference per chain with its simultaneous "
                     "envelope: inside it when the chains mix."}


def rank_figure(idata: Any, var_names: Sequence[str], figsize: tuple[float, float],
                coords: Mapping[str, Sequence[Any]] | None = None) -> Any:
    """Rank plot per variable (histograms in ArviZ 0.23, ECDF differences in 1.x).

    ArviZ draws one panel per scalar and refuses more than ``plot.max_subplots`` (40):
    ``coords`` (dimension -> the coordinate values to draw) selects a subset.

    Returns
    -------
    matplotlib.figure.Figure
    """
    az = _arviz()
    sel = {k: list(v) for k, v in (coords or {}).items()}
    if arviz_major() >= 1:
        pc = az.plot_rank(idata, var_names=list(var_names), coords=sel or None,
                          backend="matplotlib", figure_kwargs={"figsize": figsize})
        return _figure_of(pc)
    return _figure_of(az.plot_rank(idata, var_names=list(var_names), coords=sel or None,
                                   figsize=figsize))


def hdi(idata: Any, var_name: str, prob: float) -> Any:
    """Highest-density interval of one variable: array ``(..., 2)`` (lower, upper)."""
    az = _arviz()
    if arviz_major() >= 1:
        out = az.hdi(idata, var_names=[var_name], prob=prob)
        da = out[var_name]
        return np.moveaxis(np.asarray(da.values), list(da.dims).index("ci_bound"), -1)
    return np.asarray(az.hdi(idata, var_names=[var_name], hdi_prob=prob)[var_name].values)


__all__ = ["PYMC_NUTS", "RANK_PLOT_TEXT", "arviz_major", "from_dict", "group_dataset",
           "group_names", "hdi", "rank_figure", "summary", "trace_figure"]
