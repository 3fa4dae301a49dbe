"""BAH wing Q_hh replay problem (M = 0.2) built from the NASTRAN validation files.

Sources: ``bah_plane/bah_plane_qhh.op4`` (QHH, 30 matrices: per MKAERO1 card Mach 0 then
0.2; the M = 0.2 ones are matrices 8-15 and 23-29), ``bah_plane_qhh.bdf`` (MKAERO1
k list, FLFACT 6 = 30 speeds 30..450, AERO RHOREF 1.225, REFC 4 -> b = 2) and
``bah_plane_qhh.f06`` line 1768 (10 modes used, unit generalised masses). Uses
``flutterrisk.problems.cases.load_case("bah-qhh")`` once that exists.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.io.f06 import read_real_eigenvalues
from flutterrisk.io.op4 import read_op4
from flutterrisk.modal import ModalModel

KT = np.array([0.001, 0.05, 0.10, 0.20, 0.50, 1.0, 1.2, 1.5,
               2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 10.0])


def bah_problem(nastran_dir: Path) -> FlutterProblem:
    """The 10-mode BAH wing flutter problem of SUBCASE 2 (M = 0.2, PK)."""
    try:
        from flutterrisk.problems.cases import load_case  # type: ignore[import-not-found]

        prob = load_case("bah-qhh")
        if isinstance(prob, FlutterProblem):
            return prob
    except (ImportError, AttributeError, KeyError, ValueError):
        pass
    d = nastran_dir / "bah_plane"
    q = read_op4(d / "bah_plane_qhh.op4")["QHH"]
    mats = np.array([q[i] for i in list(range(8, 16)) + list(range(23, 30))])
    eig = read_real_eigenvalues(d / "bah_plane_qhh.f06")[3]
    lam = np.asarray(eig.generalized_stiffness, dtype=float)
    gm = np.asarray(eig.generalized_mass, dtype=float)
    model = ModalModel(np.diag(gm), np.diag(lam))
    gaf = GAFTable(KT, mats, semichord=2.0, mach=0.2, name="bah_plane_qhh.op4 M=0.2")
    return FlutterProblem(model, gaf, 1.225, np.linspace(30.0, 450.0, 30), name="bah-qhh")
