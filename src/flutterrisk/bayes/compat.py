"""Small adapters over ArviZ 1.x and PyMC 6, shared by the Bayesian modules and the job.

The package runs on one stack (Python 3.12: PyMC 6.4, PyTensor 3.3, ArviZ 1.3; exact
versions in ``locks/py3.12.txt``). ``pm.sample`` and ``az.from_netcdf`` return an
``xarray.DataTree``; ArviZ's plots return a ``PlotCollection``; ``az.hdi`` puts its
bounds on a ``ci_bound`` dimension. The helpers here turn these into the plain objects
the callers use (a Dataset, a matplotlib Figure, an array ``(..., 2)``). Nothing here
imports ArviZ or PyMC at import time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def _arviz() -> Any:
    """The ArviZ module, typed ``Any``: ``arviz`` ships no type information (it
    star-imports arviz_base, arviz_stats and arviz_plots inside ``try`` blocks)."""
    import arviz

    return arviz


#: ``pm.sample`` keyword that pins PyMC's own NUTS: PyMC 6 switches to nutpie when no
#: sampler is named and nutpie is installed (as it is here).
PYMC_NUTS: dict[str, str] = {"nuts_sampler": "pymc"}


def group_dataset(idata: Any, group: str = "posterior") -> Any:
    """One group (``posterior``, ``sample_stats``, ...) as a plain ``xarray.Dataset``.

    Parameters
    ----------
    idata : xarray.DataTree
        Anything with the group as an attribute (a DataTree node is converted with
        ``to_dataset``, a Dataset is returned as it is).
    group : str
        The group's name.

    Returns
    -------
    xarray.Dataset
        The group.

    Raises
    ------
    ValueError
        ``idata`` has no such group.
    """
    if not hasattr(idata, group):
        raise ValueError(f"the inference data has no {group!r} group")
    ds = getattr(idata, group)
    return ds.to_dataset() if hasattr(ds, "to_dataset") else ds


def group_names(idata: Any) -> set[str]:
    """Names of the groups of a DataTree (``{"posterior", "sample_stats", ...}``).

    Parameters
    ----------
    idata : xarray.DataTree
        The inference data.

    Returns
    -------
    set of str
        Its group paths without the slashes (the root excluded).
    """
    return {str(g).strip("/") for g in idata.groups} - {""}


def from_dict(groups: Mapping[str, Mapping[str, Any]], **kw: Any) -> Any:
    """Inference data (a DataTree) from ``{group: {variable: array (chain, draw, ...)}}``.

    Parameters
    ----------
    groups : mapping
        E.g. ``{"posterior": {...}, "sample_stats": {...}}``.
    **kw
        ``coords``, ``dims`` (passed on to ``az.from_dict``).

    Returns
    -------
    xarray.DataTree
        The inference data.
    """
    return _arviz().from_dict({k: dict(v) for k, v in groups.items()}, **kw)


def summary(idata: Any, var_names: Sequence[str]) -> Any:
    """ArviZ's summary table, unrounded.

    Parameters
    ----------
    idata : xarray.DataTree
        The inference data.
    var_names : sequence of str
        The variables to summarise.

    Returns
    -------
    pandas.DataFrame
        Indexed like ``y[fleet]``, with at least the columns ``mean``, ``sd``,
        ``r_hat``, ``ess_bulk``, ``ess_tail`` and the equal-tailed interval
        ``eti89_lb`` / ``eti89_ub``.
    """
    return _arviz().summary(idata, var_names=list(var_names), round_to="none")


def _figure_of(pc: Any) -> Any:
    """The matplotlib Figure behind an ArviZ ``PlotCollection``."""
    fig = pc.get_viz("figure")
    return fig if hasattr(fig, "savefig") else np.asarray(fig).item()


def trace_figure(idata: Any, var_names: Sequence[str], figsize: tuple[float, float]) -> Any:
    """Posterior density per chain beside each chain's trace, one row per variable
    (``az.plot_trace_dist``).

    Parameters
    ----------
    idata : xarray.DataTree
        The inference data.
    var_names : sequence of str
        The variables drawn.
    figsize : (float, float)
        Figure size (inches).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    pc = _arviz().plot_trace_dist(idata, var_names=list(var_names), backend="matplotlib",
                                  figure_kwargs={"figsize": figsize})
    return _figure_of(pc)


#: what the rank figure shows (for the report's caption)
RANK_PLOT_TEXT = ("Fractional-rank ECDF difference per chain with its simultaneous "
                  "envelope: inside it when the chains mix.")


def rank_figure(idata: Any, var_names: Sequence[str], figsize: tuple[float, float],
                coords: Mapping[str, Sequence[Any]] | None = None) -> Any:
    """Rank plot per variable: fractional-rank ECDF differences (``az.plot_rank``).

    ArviZ draws one panel per scalar and refuses more than ``plot.max_subplots`` (40):
    ``coords`` (dimension -> the coordinate values to draw) selects a subset.

    Parameters
    ----------
    idata : xarray.DataTree
        The inference data.
    var_names : sequence of str
        The variables drawn.
    figsize : (float, float)
        Figure size (inches).
    coords : mapping, optional
        Dimension -> coordinate values to draw (default all).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    sel = {k: list(v) for k, v in (coords or {}).items()}
    pc = _arviz().plot_rank(idata, var_names=list(var_names), coords=sel or None,
                            backend="matplotlib", figure_kwargs={"figsize": figsize})
    return _figure_of(pc)


def hdi(idata: Any, var_name: str, prob: float) -> Any:
    """Highest-density interval of one variable: array ``(..., 2)`` (lower, upper).

    Parameters
    ----------
    idata : xarray.DataTree
        The inference data.
    var_name : str
        The variable.
    prob : float
        The interval's probability mass, in (0, 1).

    Returns
    -------
    ndarray, shape (..., 2)
        Lower and upper bounds, over the variable's non-sample dimensions.
    """
    da = _arviz().hdi(idata, var_names=[var_name], prob=prob)[var_name]
    return np.moveaxis(np.asarray(da.values), list(da.dims).index("ci_bound"), -1)


__all__ = ["PYMC_NUTS", "RANK_PLOT_TEXT", "from_dict", "group_dataset", "group_names",
           "hdi", "rank_figure", "summary", "trace_figure"]
