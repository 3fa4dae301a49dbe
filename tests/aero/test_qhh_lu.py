"""``gaf_table`` through the cached AIC LU factors equals the direct solve."""

from __future__ import annotations

import numpy as np
import pytest

from flutterrisk.aero import qhh, splines
from flutterrisk.aero.aic_cache import AICCache
from flutterrisk.aero.panels import mesh_from_deck
from flutterrisk.io.nastran import read_deck


@pytest.fixture(scope="module")
def bah(nastran_dir):
    deck = read_deck(nastran_dir / "bah_plane" / "bah_plane.bdf")
    mesh = mesh_from_deck(deck)
    return deck, mesh, splines.assemble(mesh, splines.specs_from_deck(deck, mesh))


def test_lu_table_equals_direct_solve_for_two_structures(bah) -> None:
    deck, mesh, spl = bah
    b = deck.aero.cref / 2
    ks = [0.0, 0.1, 0.5, 1.0]
    rng = np.random.default_rng(3)
    cache = AICCache()
    for _ in range(2):  # the second structure is served by the kept factors
        phi = rng.standard_normal((spl.g_disp.shape[1], 4))
        tab = qhh.gaf_table(mesh, spl, phi, 0.2, ks, b, symmetry=1, cache=cache)
        for i, k in enumerate(ks):
            aic = cache.get(mesh, 0.2, k, b, 1)
            ref = qhh.qhh_matrix(mesh, aic, spl, phi, k, b)
            np.testing.assert_allclose(tab.matrices[i], ref, rtol=1e-11,
                                       atol=1e-12 * np.abs(ref).max())
    assert cache.misses == len(ks)
    assert len(cache._lu) == len(ks)
    cache.clear()
    assert len(cache._lu) == 0
