"""The deck path holds the FE ``ModesResult`` itself (issue 9, "One modes container").

pt145.bdf is used because its 11 spline grids have a displacement system (GRID CD
= 1), so the CD -> basic rotation of :meth:`ModesResult.basic_shapes` is exercised.
References are closed forms or the same quantity computed independently here.
"""

from __future__ import annotations

import dataclasses
import types
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import DeckError, InputError
from flutterrisk.problems.deck import DeckAnalysis, _as_modes_result
from flutterrisk.structures.fe import ModesResult
from flutterrisk.structures.fe.assembly import DofMap


@pytest.fixture(scope="module")
def pt145(nastran_dir: Path) -> DeckAnalysis:
    return DeckAnalysis.from_file(nastran_dir / "pt145" / "pt145.bdf")


def _per_grid_basic(da: DeckAnalysis, modes: ModesResult, nids: list[int]) -> np.ndarray:
    """Basic-frame shapes grid by grid from the deck's CORD cards (u_basic = A^T u_cd)."""
    out = []
    for nid in nids:
        g = da.deck.grids[nid]
        loc = np.array([modes.shape(nid, c) for c in range(1, 7)])
        t = np.eye(3) if not g.cd else np.asarray(da.deck.coords[g.cd].axes_at(
            np.asarray(g.xyz)))
        out.append(np.concatenate([t.T @ loc[:3], t.T @ loc[3:]]))
    return np.array(out)


def test_deck_modes_are_the_fe_modes_result(pt145: DeckAnalysis) -> None:
    m = pt145.modes()
    assert isinstance(m, ModesResult)
    assert m.n_modes == 3                                    # PARAM LMODES 3
    ids = [int(g) for g in pt145.splines.grid_ids]
    assert all(pt145.deck.grids[g].cd for g in ids)          # the CD path is exercised
    np.testing.assert_array_equal(m.basic_shapes(ids), _per_grid_basic(pt145, m, ids))
    gs = _per_grid_basic(pt145, m, ids)
    ax = pt145._axes
    phi = np.concatenate([np.einsum("ab,gbm->gam", ax, gs[:, :3]),
                          np.einsum("ab,gbm->gam", ax, gs[:, 3:])], axis=1).reshape(-1, 3)
    np.testing.assert_array_equal(pt145.spline_shapes(m), phi)


def test_a_modes_result_is_taken_as_it_is(pt145: DeckAnalysis) -> None:
    m = pt145.modes()
    assert _as_modes_result(pt145.deck, m, pt145.fe) is m


def test_result_without_generalized_stiffness(pt145: DeckAnalysis) -> None:
    """A replayed result (shapes, frequencies, mass; no stiffness, no CD axes) is packed
    with gk = gm (2 pi f)^2 and the deck's displacement systems."""
    res = pt145.fe.modes(method=pt145.deck.subcases[0].method)
    replay = types.SimpleNamespace(frequencies_hz=res.frequencies_hz, shapes=res.shapes,
                                   generalized_mass=res.generalized_mass)
    packed = _as_modes_result(pt145.deck, replay)
    assert isinstance(packed, ModesResult)
    np.testing.assert_array_equal(packed.generalized_stiffness, res.generalized_mass
                                  * (2 * np.pi * res.frequencies_hz) ** 2)
    ids = [int(g) for g in pt145.splines.grid_ids]
    np.testing.assert_array_equal(packed.basic_shapes(ids), res.basic_shapes(ids))
    a = pt145.flutter_for_fe(replay).subcases[0]
    b = pt145.flutter_for_fe(res).subcases[0]
    assert len(a.flutter_points) == len(b.flutter_points) > 0
    for p, q in zip(a.flutter_points, b.flutter_points):
        assert p.velocity == pytest.approx(q.velocity, rel=1e-8)
        assert p.frequency_hz == pytest.approx(q.frequency_hz, rel=1e-8)
    with pytest.raises(InputError, match="rows"):
        pt145.flutter_for_fe(types.SimpleNamespace(frequencies_hz=res.frequencies_hz,
                                                   shapes=res.shapes[1:]))


def test_spline_grid_missing_from_the_modes_names_the_grid(pt145: DeckAnalysis) -> None:
    m = pt145.modes()
    g0 = int(pt145.splines.grid_ids[0])
    keep = m.dof_map.nids != g0
    rows = m.dof_map.grid_dofs(m.dof_map.nids[keep]).reshape(-1)
    bad = dataclasses.replace(m, dof_map=DofMap(m.dof_map.nids[keep]), shapes=m.shapes[rows],
                              grid_axes=None if m.grid_axes is None else m.grid_axes[keep])
    with pytest.raises(DeckError, match=f"grid {g0} used by a spline") as exc:
        pt145.spline_shapes(bad)
    assert exc.value.card == "SET1"
