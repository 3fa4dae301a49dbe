"""Cache of doublet-lattice AIC matrices, keyed by the aero mesh, Mach, k and symmetry.

AICs depend only on the planform, the Mach number, the reduced frequency (with
its reference semichord) and the XZ symmetry, not on the structure: one cache
serves every structural variant of a Monte Carlo run. Entries live in memory
and, when a directory is given, on disk as ``<key>.npz`` written atomically
(temporary file + ``os.replace``), so concurrent workers may share the folder.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

from flutterrisk.aero import dlm
from flutterrisk.aero.panels import AeroMesh
from flutterrisk.errors import InputError

__all__ = [
    "FORMULATION_VERSION",
    "AICCache",
    "aic_key",
    "default_cache",
]


#: bump when the AIC formulation changes so that stale disk entries are ignored
FORMULATION_VERSION = "dlm-quartic-1"


def aic_key(mesh: AeroMesh, mach: float, k: float, semichord: float,
            symmetry: int = 0, kernel: str = "quartic") -> str:
    """Hex key of one AIC: SHA-256 of mesh fingerprint, M, k/b, symmetry and kernel.

    Parameters
    ----------
    mesh : AeroMesh
        The box mesh (its geometry fingerprint).
    mach, k, semichord : float
        Mach number, reduced frequency and reference semichord ``b``.
    symmetry : {-1, 0, 1}
        XZ-plane symmetry.
    kernel : str
        DLM kernel approximation.

    Returns
    -------
    str
        The hex digest.
    """
    h = hashlib.sha256()
    h.update(FORMULATION_VERSION.encode())
    h.update(kernel.encode())
    h.update(mesh.fingerprint().encode())
    h.update(np.array([float(mach), float(k) / float(semichord), float(symmetry)]).tobytes())
    return h.hexdigest()[:40]


class AICCache:
    """In-memory (and optionally on-disk) store of :func:`flutterrisk.aero.dlm.aic_matrix`.

    Parameters
    ----------
    directory : str or Path, optional
        Folder for ``.npz`` entries (created if missing). None: memory only.
    max_memory_entries : int
        Oldest in-memory entries are dropped beyond this count (disk keeps them).

    Attributes
    ----------
    hits, misses : int
        Counters (memory or disk hit / computed).
    """

    def __init__(self, directory: str | Path | None = None,
                 max_memory_entries: int = 256) -> None:
        self.directory = None if directory is None else Path(directory)
        if self.directory is not None:
            try:
                self.directory.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise InputError(f"AIC cache directory {str(self.directory)!r} cannot be "
                                 f"created: {exc}") from None
        if max_memory_entries < 1:
            raise InputError(f"max_memory_entries must be >= 1, got {max_memory_entries}")
        self.max_memory_entries = int(max_memory_entries)
        self._mem: dict[str, np.ndarray] = {}
        self._lu: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.hits = 0
        self.misses = 0

    def __len__(self) -> int:
        return len(self._mem)

    def _path(self, key: str) -> Path | None:
        return None if self.directory is None else self.directory / f"{key}.npz"

    def _remember(self, key: str, a: np.ndarray) -> None:
        self._mem[key] = a
        while len(self._mem) > self.max_memory_entries:
            self._mem.pop(next(iter(self._mem)))

    def get(self, mesh: AeroMesh, mach: float, k: float, semichord: float,
            symmetry: int = 0, kernel: dlm.Kernel = "quartic") -> np.ndarray:
        """The AIC ``D(M, k)`` (read-only array), computed once per key."""
        key = aic_key(mesh, mach, k, semichord, symmetry, kernel)
        a = self._mem.get(key)
        if a is not None:
            self.hits += 1
            return a
        path = self._path(key)
        if path is not None and path.exists():
            try:
                with np.load(path) as z:
                    a = np.array(z["aic"])
                if a.shape != (mesh.n_boxes, mesh.n_boxes):
                    a = None
            except (OSError, ValueError, KeyError):
                a = None  # unreadable entry: recompute and overwrite
            if a is not None:
                a.setflags(write=False)
                self.hits += 1
                self._remember(key, a)
                return a
        self.misses += 1
        a = dlm.aic_matrix(mesh, mach, k, semichord, symmetry, kernel=kernel)
        a.setflags(write=False)
        self._remember(key, a)
        if path is not None:
            self._write(path, a)
        return a

    def _lookup(self, key: str, mesh: AeroMesh) -> np.ndarray | None:
        a = self._mem.get(key)
        if a is not None:
            return a
        path = self._path(key)
        if path is None or not path.exists():
            return None
        try:
            with np.load(path) as z:
                a = np.array(z["aic"])
        except (OSError, ValueError, KeyError):
            return None  # unreadable entry: recompute and overwrite
        if a.shape != (mesh.n_boxes, mesh.n_boxes):
            return None
        a.setflags(write=False)
        self._remember(key, a)
        return a

    def get_many(self, mesh: AeroMesh, mach: float, reduced_frequencies: np.ndarray | list[float],
                 semichord: float, symmetry: int = 0, kernel: dlm.Kernel = "quartic"
                 ) -> list[np.ndarray]:
        """:meth:`get` for several ``k`` at one Mach: the missing AICs are computed
        together by :func:`flutterrisk.aero.dlm.aic_matrices` (shared pair work)."""
        ks = [float(k) for k in np.asarray(reduced_frequencies, dtype=float).reshape(-1)]
        keys = [aic_key(mesh, mach, k, semichord, symmetry, kernel) for k in ks]
        out: list[np.ndarray | None] = [self._lookup(key, mesh) for key in keys]
        miss = [i for i, a in enumerate(out) if a is None]
        self.hits += len(ks) - len(miss)
        self.misses += len(miss)
        if miss:
            new = dlm.aic_matrices(mesh, mach, [ks[i] for i in miss], semichord, symmetry,
                                   kernel=kernel)
            for j, i in enumerate(miss):
                a = new[j].copy()
                a.setflags(write=False)
                self._remember(keys[i], a)
                path = self._path(keys[i])
                if path is not None:
                    self._write(path, a)
                out[i] = a
        return [a for a in out if a is not None]

    def get_many_lu(self, mesh: AeroMesh, mach: float,
                    reduced_frequencies: np.ndarray | list[float], semichord: float,
                    symmetry: int = 0, kernel: dlm.Kernel = "quartic"
                    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """LU factors (``scipy.linalg.lu_factor``) of the AICs of :meth:`get_many`.

        Kept in memory (not on disk) next to the AICs, with the same bound on the
        number of entries; a structural variant then only back-substitutes.
        """
        from scipy.linalg import lu_factor

        ks = [float(k) for k in np.asarray(reduced_frequencies, dtype=float).reshape(-1)]
        keys = [aic_key(mesh, mach, k, semichord, symmetry, kernel) for k in ks]
        if all(key in self._lu for key in keys):
            self.hits += len(keys)
            return [self._lu[key] for key in keys]
        aics = self.get_many(mesh, mach, ks, semichord, symmetry, kernel)
        for key, a in zip(keys, aics):
            if key not in self._lu:
                lu, piv = lu_factor(a, check_finite=False)
                lu.setflags(write=False)
                self._lu[key] = (lu, piv)
                while len(self._lu) > self.max_memory_entries:
                    self._lu.pop(next(iter(self._lu)))
        return [self._lu[key] for key in keys]

    def _write(self, path: Path, a: np.ndarray) -> None:
        assert self.directory is not None
        fd, tmp = tempfile.mkstemp(prefix=".aic-", suffix=".npz", dir=self.directory)
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, aic=a)
            os.replace(tmp, path)
        except OSError:
            if os.path.exists(tmp):
                os.unlink(tmp)

    def clear(self, disk: bool = False) -> None:
        """Forget the in-memory entries (and the disk ones when ``disk``)."""
        self._mem.clear()
        self._lu.clear()
        if disk and self.directory is not None:
            for p in self.directory.glob("*.npz"):
                p.unlink(missing_ok=True)


_DEFAULT: AICCache | None = None


def default_cache() -> AICCache:
    """Process-wide cache; on disk in ``$FLUTTERRISK_AIC_CACHE`` when that is set.

    Returns
    -------
    AICCache
        The same object for every call of the process.
    """
    global _DEFAULT
    if _DEFAULT is None:
        d = os.environ.get("FLUTTERRISK_AIC_CACHE")
        _DEFAULT = AICCache(d if d else None)
    return _DEFAULT
