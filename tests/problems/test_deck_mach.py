"""Mach interpolation of Q_hh between MKAERO Mach numbers (DeckAnalysis.qhh).

bah_plane_qhh.bdf lists MKAERO1 Machs 0.0 and 0.2. NASTRAN interpolates the
aerodynamic matrices linearly in Mach for a flight Mach between two MKAERO Machs;
``mach_interpolation="exact"`` runs the DLM at the Mach itself. Checks: the
NASTRAN-like table at M 0.1 is exactly the mean of the 0.0 and 0.2 tables, it is
close to the exact one (Prandtl-Glauert 1/beta is nearly linear in M there:
1/beta(0.1) - mean(1/beta(0), 1/beta(0.2)) = -0.0052, so Q differs by well under
1 %), MKAERO Machs are computed exactly, and a Mach outside the range warns.
"""

from __future__ import annotations

import numpy as np
import pytest

from flutterrisk.aero.aic_cache import AICCache
from flutterrisk.errors import InputError
from flutterrisk.problems.deck import DeckAnalysis

KS = np.array([0.1, 0.5])


@pytest.fixture(scope="module")
def bah(nastran_dir):
    path = nastran_dir / "bah_plane" / "bah_plane_qhh.bdf"
    cache = AICCache()
    da = DeckAnalysis.from_file(path, cache=cache)
    ex = DeckAnalysis(da.deck, cache=cache, mach_interpolation="exact")
    return da, ex, da.modes()


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_linear_in_mach_between_mkaero_machs(bah):
    da, ex, modes = bah
    assert list(da.mkaero_machs()) == [0.0, 0.2]
    q0 = da.qhh(0.0, modes, KS).matrices
    q2 = da.qhh(0.2, modes, KS).matrices
    t = da.qhh(0.1, modes, KS)
    assert t.mach == 0.1
    assert np.allclose(t.matrices, 0.5 * (q0 + q2), rtol=0, atol=1e-12 * np.abs(q2).max())
    q1 = ex.qhh(0.1, modes, KS).matrices
    err = _rel(t.matrices, q1)
    assert 1e-6 < err < 0.01
    # on an MKAERO Mach both options run the DLM there
    assert np.array_equal(ex.qhh(0.2, modes, KS).matrices, q2)


def test_outside_the_mkaero_range_warns_and_computes_at_the_mach(bah):
    da, ex, modes = bah
    with pytest.warns(UserWarning, match="outside the MKAERO Mach range"):
        t = da.qhh(0.3, modes, KS)
    assert np.array_equal(t.matrices, ex.qhh(0.3, modes, KS).matrices)


def test_bad_option(bah):
    da = bah[0]
    with pytest.raises(InputError, match="mach_interpolation"):
        DeckAnalysis(da.deck, mach_interpolation="cubic")
