"""Batch p-k kernel started from an earlier sweep's end state (``start_roots``)."""

from __future__ import annotations

import dataclasses
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.flutter.batch import solve_batch
from flutterrisk.flutter.pk import solve_pk

from ._bah import bah_problem
from ._sections import typical_section_problem
from ._tolerances import batch_error, pk_error


def _problems():
    out = [("typical section", typical_section_problem)]
    root = os.environ.get("FLUTTERRISK_VALIDATION_DIR")
    if root and (Path(root) / "nastran" / "bah_plane").is_dir():
        out.append(("BAH", lambda: bah_problem(Path(root) / "nastran")))
    return out


#: the sweeps' relative speed tolerance here
SPEED_TOL = 1e-4


def _batch_error(v_dg_dv: float) -> float:
    return batch_error(SPEED_TOL, v_dg_dv)


def _solve(prob, **kw):
    m = prob.model
    c = None if m.damping is None else m.damping
    return solve_batch(prob, m.mass, m.stiffness, c, speed_tol=SPEED_TOL, extrapolate=True,
                       **kw)


@pytest.mark.parametrize("name,make", _problems(), ids=[n for n, _ in _problems()])
def test_split_sweep_continued_from_end_state_equals_one_sweep(name, make) -> None:
    """The table cut in two below the crossing: the second part started from the first
    part's end state finds the crossing of the whole table, and solve_pk's (reference),
    each to the sum of the two paths' errors (``_tolerances.batch_error`` and
    ``pk_error``, with the crossing's slope ``V dg/dV`` from solve_pk)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob = make()
        whole = _solve(prob)
        v = np.asarray(prob.velocities, float)
        vf = float(whole.flutter_speed[0])
        assert np.isfinite(vf)
        cut = int(np.searchsorted(v, vf)) - 2  # last table speed of the first part
        assert cut >= 2
        first = _solve(dataclasses.replace(prob, velocities=v[: cut + 1]))
        assert first.flutter_speed[0] == np.inf  # the crossing is in the second part
        second = _solve(dataclasses.replace(prob, velocities=v[cut + 1:]),
                        start_roots=first.extra["end_roots"],
                        start_vectors=first.extra["end_vectors"])
        ref = solve_pk(prob, extrapolate=True).critical
    v_dg_dv = ref.velocity * ref.damping_slope
    assert v_dg_dv > 0  # a crossing from below: the slope is the derivation's
    assert second.flutter_speed[0] == pytest.approx(vf, rel=2 * _batch_error(v_dg_dv))
    assert second.mode[0] == whole.mode[0]
    assert second.status == ["ok"]
    assert second.flutter_speed[0] == pytest.approx(
        ref.velocity, rel=_batch_error(v_dg_dv) + pk_error(v_dg_dv))
    # the end state of the first part: eigenvectors scaled to a largest entry of 1
    u = first.extra["end_vectors"][0]
    np.testing.assert_allclose(np.abs(u).max(axis=0), 1.0, rtol=1e-12)
    assert first.extra["end_roots"].shape == (1, prob.model.n_modes)


@pytest.mark.parametrize("name,make", _problems(), ids=[n for n, _ in _problems()])
def test_restart_above_the_only_crossing_finds_none(name, make) -> None:
    """solve_pk finds one crossing on these tables: the sweep restarted just above it
    from the end state finds no other."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob = make()
        assert len(solve_pk(prob, extrapolate=True).flutter_points) == 1
        b = _solve(prob)
        v1 = float(b.flutter_speed[0])
        nxt = _solve(dataclasses.replace(
            prob, velocities=np.linspace(1.002 * v1, prob.velocities[-1], 25)),
            start_roots=b.extra["end_roots"], start_vectors=b.extra["end_vectors"])
    assert nxt.flutter_speed[0] == np.inf and nxt.status == ["no-flutter"]


def test_bad_start_state() -> None:
    prob = typical_section_problem()
    n = prob.model.n_modes
    with pytest.raises(InputError, match="go together"):
        _solve(prob, start_roots=np.ones(n, complex))
    with pytest.raises(InputError, match="shapes"):
        _solve(prob, start_roots=np.ones(n + 1, complex), start_vectors=np.eye(n))
    with pytest.raises(InputError, match="non-finite"):
        _solve(prob, start_roots=np.full(n, np.nan, complex), start_vectors=np.eye(n))
    m = prob.model
    with pytest.raises(InputError, match="p-k method"):
        solve_batch(prob, m.mass, m.stiffness, method="ss", start_roots=np.ones(n),
                    start_vectors=np.eye(n))
