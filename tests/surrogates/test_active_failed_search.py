"""A design-point search that fails gives no design point (issue 25).

On the 100-D subspace parabola the searches ran out of SLSQP iterations, returned
their start, and the refinement accepted that start (pushed onto the limit state) as
the design point of a new region; the mixture then dropped it as negligible, and the
POF came out at half the truth, trusted at c.o.v. 0.03 (commit 8650269). Here SLSQP
(and every retry of :func:`flutterrisk.surrogates.active._dp_search`) is made to fail
as it did there, returning its start with ``success=False``: the point must not be
accepted, and a region found only by failed searches must leave the result flagged.
"""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import optimize

import flutterrisk.surrogates.active as act
from flutterrisk.surrogates.active import AKLoop, _Kriging, _LimitState, _refine_dp
from flutterrisk.surrogates.limit_states import series_linear


def _failing_minimize(fails):
    """``scipy.optimize.minimize``, except where ``fails(x)`` at its start or at its
    solution: there it stops at its start, "Iteration limit reached" (SLSQP's status
    9), as the 100-D searches did."""
    def minimize(fun, x0, *args, **kw):
        res = None if fails(np.asarray(x0)) else optimize.minimize(fun, x0, *args, **kw)
        if res is None or fails(res.x):
            return optimize.OptimizeResult(x=np.array(x0, dtype=float), success=False,
                                           status=9, message="Iteration limit reached")
        return res
    return SimpleNamespace(minimize=minimize)


def test_a_failed_search_is_not_accepted_as_a_design_point(monkeypatch) -> None:
    """``g = 3 - u1`` from ``(3, 2)``: on the limit state, but 2 away from the design
    point ``(3, 0)``. With the search failing, the old refinement accepted ``(3, 2)``
    (``g = 0`` there and the "search" did not move)."""
    rng = np.random.default_rng(0)
    ls = _LimitState(lambda u: 3.0 - u[:, 0], 2, None)
    ls(rng.standard_normal((12, 2)) * 2)
    krig = _Kriging(2, rng)
    krig.fit(*ls.doe())
    monkeypatch.setattr(act, "optimize", _failing_minimize(lambda x0: True))
    c, accepted = _refine_dp(ls, krig, np.array([3.0, 2.0]))
    assert not accepted, c
    # the searches are what failed: with them working the same start converges
    monkeypatch.setattr(act, "optimize", optimize)
    c, accepted = _refine_dp(ls, krig, np.array([3.0, 2.0]))
    assert accepted and np.allclose(c, [3.0, 0.0], atol=0.05), c


# 3.6 s of CPU (2026-12-24; 2.3 s with 4000 candidates): over the 2 s of a new default
# test (docs/DESIGN.md 'Test budget'); the default suite keeps the unit tests here
@pytest.mark.slow
def test_a_region_only_failed_searches_reach_is_flagged(monkeypatch) -> None:
    """Two linear branches 127 degrees apart (``beta`` 3.9 at ``(3.9, 0)``, 4.0 at
    ``(-2.4, 3.2)``, as in test_active_regions.py); every search started or ending at
    ``u1 < 0`` fails, so the second region's design point cannot be found. Before, its
    candidates' failed searches were accepted at their starts pushed onto the limit
    state and the result trusted; now they are left unexplained and flagged."""
    monkeypatch.setattr(act, "optimize", _failing_minimize(lambda x0: x0[0] < 0))
    rng = np.random.default_rng(1)  # (seeds 0, 2: the first centre is flagged instead)
    g = series_linear((3.9, 4.0), np.array([[1.0, -0.6], [0.0, 0.8]]))
    loop = AKLoop(_LimitState(g, 2, None), _Kriging(2, rng), rng, target_cov=0.1,
                  n_initial=12, n_candidates=10_000, max_candidates=1_000_000, n_verify=4,
                  max_restarts=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = loop.run()
    assert r.method == "ak-is"
    assert not r.trusted
    assert any("unexplained" in f for f in r.flags), r.flags
    assert r.design_points is not None
    assert np.all(r.design_points[:, 0] > 0), r.design_points  # no region at u1 < 0


class _GivenPoints(AKLoop):
    """Every design-point search converges where it starts (the points are given)."""

    def design_point_search(self, start, krig=None):
        return np.asarray(start, dtype=float), True


def _given_loop() -> _GivenPoints:
    rng = np.random.default_rng(0)
    loop = _GivenPoints(_LimitState(lambda u: 3.5 - u[:, 0], 2, None), _Kriging(2, rng), rng,
                        target_cov=0.1, n_initial=12, n_candidates=1000,
                        max_candidates=10_000, n_verify=4)
    loop.centers, loop.mix = np.array([[3.5, 0.0]]), np.ones(1)
    return loop


@pytest.mark.parametrize("converged", [True, False])
def test_a_region_below_the_mixture_floor(converged: bool) -> None:
    """A region at ``|u| = 5.5`` next to one at 3.5: ``Phi(-5.5) / Phi(-3.5) = 8e-5``,
    below the floor of 1e-3, so the mixture leaves it out. A converged design point
    is "found, negligible" (``negligible_design_points``, not flagged); a centre that
    is no converged design point is flagged, not dropped silently."""
    loop = _given_loop()
    far = np.array([0.0, 5.5])
    if not converged:
        loop.unconverged.append(far)
    found, changed = loop._rebuild_mixture([np.array([3.5, 0.0]), far], 1)
    assert (found, changed) == (0, True)
    assert loop.centers is not None and loop.centers.tolist() == [[3.5, 0.0]]
    if converged:
        assert not loop.flags
        assert np.array_equal(np.array(loop.negligible), far[None])
    else:
        assert not loop.negligible
        assert any("not a converged design point" in f for f in loop.flags), loop.flags
