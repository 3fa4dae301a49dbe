"""Run store of the virtual tests: one logical xarray Dataset kept as NetCDF4 files.

Logical content
---------------
dims ``run`` (the run index, the key of a run), ``feature`` (named input features),
``mode`` (the first natural frequencies kept). Variables:

============================  ===============  ======================================
``features``                  (run, feature)   input features (standard-normal field
                                               features, damage features)
``flutter_speed``             (run,)           critical flutter speed [deck units];
                                               NaN when none below ``v_max`` or failed
``flutter_frequency``         (run,)           its frequency [Hz]
``mechanism``                 (run,)           mechanism label (dominant modes)
``mechanism_class``           (run,)           coarse class (e.g. ``"fin"``/``"rudder"``)
``critical_mode``             (run,)           1-based unstable branch (0: none)
``divergence_speed``          (run,)           lowest divergence speed, NaN if none
``natural_frequencies``       (run, mode)      first natural frequencies [Hz]
``status``                    (run,)           ``"ok"``, ``"no_flutter"``, ``"failed"``
``reason``                    (run,)           why a run failed ("" otherwise)
``warnings``                  (run,)           tracking/convergence warnings, "; "-joined
``elapsed``                   (run,)           wall time of the run [s]
``class_flutter_speed``       (run,            lowest flutter speed of each mechanism
                              mech_class)      class found below ``v_max`` (NaN: none)
``class_flutter_frequency``   (run,            its frequency [Hz]
                              mech_class)
``participation``             (run, mode)      participation of each natural mode in
                                               the critical point (NaN: none)
``soft``                      (run,)           1 when the critical crossing is soft
                                               (its branch's damping peaks within
                                               ``crossing.HUMP_TOL`` of zero), else 0;
                                               NaN for runs stored before it was kept
``peak_damping``              (run,)           the refined peak ``g`` of a soft
                                               crossing (NaN otherwise)
============================  ===============  ======================================

The persistence code below is generic: any further variable of the per-run datasets
(with the ``run`` dim and any other dims) is written, merged and read back as is.
Attributes hold the identity of the experiment (``deck_sha256``, ``sampler_version``,
``model_generator_version``, ``flutterrisk_version``, ``seed``, ``damage``, ...).

On disk
-------
A store is a **folder** (its name is whatever the user gave, e.g. ``runs.nc``) of
self-describing NetCDF4 (h5netcdf) *parts* ``part-FFFFFF-LLLLLL-<sha256>.nc``, each
holding the runs of flushes ``F..L`` with the full attributes; ``<sha256>`` is the first
32 hex digits of the SHA-256 of the part's bytes (``sha256sum`` shows it). The name is
therefore unique to the content (two writers never produce the same name, and a part is
linked into place with :func:`os.link`, which never overwrites), and every read checks
it: a part changed on disk after it was written (a flipped bit anywhere: data, strings,
attributes or HDF5 metadata) is refused and named, with the way to recover (delete the
part; the resume recomputes its runs). Parts named ``part-FFFFFF-LLLLLL.nc`` by earlier
versions carry no checksum and are read as they are. A flush writes only its new runs as
one part, so a flush costs O(chunk), not O(runs so far) as when the whole file was
rewritten each time (O(n^2) for a run). To keep the number of files small (a resume
reads them all), parts are merged size-tiered, as in a log-structured merge tree: when
the newest ``T = 8`` parts are of about one size (the oldest of them at most ``T`` times
the newest) they are merged into one. Any ``T`` consecutive parts then shrink by more
than ``T``, so there are at most about ``(T - 1) log_T(n / chunk) + T`` parts (20 for
10,000 runs in chunks of 8), a flush writes 1 + 1/T + ... ~ 1.14 files on average, and
each run is rewritten about ``log_T(n / chunk)`` times in all, against ``n / (2 chunk)``
times when the whole file was rewritten (``benchmarks/bench_store.py`` measures it).

One writer at a time: :meth:`RunStore.open` takes an exclusive lock
(:func:`fcntl.flock`) on the file ``.<name>.lock`` beside the store and holds it until
:meth:`RunStore.close`; a second writer is refused with the holder's PID and host, or
waits for it (``wait_lock``). The kernel drops the lock when the holder dies, so a
killed writer leaves no stale lock. Readers (:func:`load_store`) take no lock: they see
complete parts only, and read again when a concurrent merge deleted a part under them.

Every file is written atomically (temporary file in the folder, fsync, link or
:func:`os.replace`, fsync of the folder), so a SIGKILL at any moment leaves complete
parts only; the folder
itself appears with its first part complete (built in a temporary folder beside it,
then renamed). A merge
writes the merged part before deleting its sources; a part whose flush range lies
inside another's and whose runs are all in it is the leftover of an interrupted merge
and is ignored (and deleted by the next writer). Runs are keyed by index: a run present
twice is read once.

NetCDF parts rather than zarr: a zarr append (``to_zarr(append_dim="run")``) resizes
each array in turn, so a kill in the middle leaves arrays of different lengths; the
per-part files need no new dependency and every part is itself a valid NetCDF file.

What a store promises about its numbers
---------------------------------------
A run's results depend only on the experiment's identity (deck, seed, damage, settings),
the run index and the numeric stack (library versions, CPU): not on chunking, on the
number of workers, on the backend (serial, joblib, Dask) or on the BLAS threads the
process started with, bit for bit, while the evaluator fixes its BLAS thread count
(``TailEvaluator(blas_threads=1)``, the default). So a store resumed in another process
configuration on the same machine and stack holds the runs a single session would have
written (``tests/cli/test_sample_dask.py``,
``tests/virtual_tests/test_deck_evaluator_blas_threads.py``).
Across machines or library versions (which the identity does not record) the promise is
the solver's tolerance, not the last bit: a run solved elsewhere agrees with a stored
one to the tolerance of its crossing search (``docs/DESIGN.md``, "Tolerances in tests").

Readers use :func:`load_store` (alias :func:`open_store`), which also reads the single
NetCDF file that earlier versions wrote (and that :func:`compact_store` /
``flutterrisk store compact`` write). Appending to such a single-file store converts it
into a folder first (the file becomes the first part; crash-safe, see
:func:`_convert_single_file`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import glob
import hashlib
import io
import os
import re
import shutil
import socket
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from flutterrisk.errors import InputError, StoreError
from flutterrisk.provenance import file_sha256

__all__ = [
    "CLASS_DIM",
    "IDENTITY_KEYS",
    "RunResult",
    "RunStore",
    "StoreLock",
    "compact_store",
    "load_store",
    "open_store",
    "store_sha256",
    "write_atomic",
    "write_part",
]


#: dimension of the per-class variables; not ``mechanism_class``, which is already the
#: (run,) variable of the critical point's class (xarray forbids a dimension named
#: like a non-coordinate variable)
CLASS_DIM = "mech_class"

#: attributes that must match for a store to be extended
IDENTITY_KEYS = ("deck_sha256", "sampler_version", "model_generator_version", "seed", "damage")


@dataclass
class RunResult:
    """Outcome of one virtual test (one structural variant).

    Attributes
    ----------
    index : int
        The run's index in the experiment.
    features : ndarray
        Its features (the store's ``feature_names`` order).
    status : {"ok", "no_flutter", "failed"}
        Outcome.
    flutter_speed, flutter_frequency : float
        The critical flutter point [deck units, Hz]; NaN without one.
    mechanism, mechanism_class : str
        Its mechanism label (modes taking part) and class.
    critical_mode : int
        The critical branch (1-based).
    divergence_speed : float
        Lowest divergence speed; NaN without one.
    natural_frequencies : ndarray
        Kept natural frequencies [Hz].
    reason : str
        Why it failed.
    warnings : tuple of str
        Warnings of the solution.
    elapsed : float
        Wall time [s].
    class_flutter_speed, class_flutter_frequency : dict
        Lowest flutter speed / frequency of each mechanism class found below ``v_max``
        (a class searched but not found is NaN).
    participation : ndarray
        Each natural mode's participation in the critical point.
    soft, peak_damping : bool, float
        Whether the critical crossing is soft, and its refined peak damping.
    """

    index: int
    features: np.ndarray
    status: str = "ok"
    flutter_speed: float = float("nan")
    flutter_frequency: float = float("nan")
    mechanism: str = ""
    mechanism_class: str = ""
    critical_mode: int = 0
    divergence_speed: float = float("nan")
    natural_frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reason: str = ""
    warnings: tuple[str, ...] = ()
    elapsed: float = float("nan")
    #: lowest flutter speed / frequency of each mechanism class found below ``v_max``
    #: (class -> value; a class searched but not found is NaN)
    class_flutter_speed: dict[str, float] = field(default_factory=dict)
    class_flutter_frequency: dict[str, float] = field(default_factory=dict)
    #: participation of each natural mode (1-based store ``mode`` order) in the critical
    #: point; modes the flutter solution did not use are 0
    participation: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the critical crossing is soft (:mod:`flutterrisk.flutter.crossing`: a damping hump
    #: within ``HUMP_TOL`` of zero) and its refined peak damping (NaN when not soft)
    soft: bool = False
    peak_damping: float = float("nan")

    @classmethod
    def failed(cls, index: int, n_features: int, reason: str, elapsed: float = float("nan"),
               features: np.ndarray | None = None) -> RunResult:
        """A failed run (kept in the store with its reason)."""
        f = np.full(n_features, np.nan) if features is None else features
        return cls(index, f, status="failed", reason=reason, elapsed=elapsed)


#: file names of the parts of a store folder: flush range ``first``-``last`` and the
#: SHA-256 prefix of the content (absent in the parts of earlier versions)
_PART_RE = re.compile(r"^part-(\d{6,})-(\d{6,})(?:-([0-9a-f]{32}))?\.nc$")
#: hex digits of the SHA-256 kept in a part's name (128 bits)
_DIGEST_LEN = 32
#: suffix of the temporary folder in which a new store folder gets its first part
_NEW_DIR = ".new-store.tmp"
#: size-tiered merging: the newest _FAN_IN parts are merged into one when the oldest of
#: them holds at most _FAN_IN times the runs of the newest (all of about one size)
_FAN_IN = 8


def _part_name(first: int, last: int, digest: str | None = None) -> str:
    """File name of a part (``digest`` None: the unchecked name of earlier versions)."""
    tail = "" if digest is None else f"-{digest[:_DIGEST_LEN]}"
    return f"part-{first:06d}-{last:06d}{tail}.nc"


def _digest(data: bytes) -> str:
    """The part-name checksum of a part's bytes (SHA-256 prefix, hex)."""
    return hashlib.sha256(data).hexdigest()[:_DIGEST_LEN]


def store_sha256(path: str | Path) -> str:
    """The identity of a run store as a surrogate card records it (``training_store_sha256``).

    Parameters
    ----------
    path : str or Path
        A single-file store, or a store folder.

    Returns
    -------
    str
        The SHA-256 (hex) of a single file's bytes; of a folder, the SHA-256 over its
        ``part-*.nc`` files in name order, each contributing its name and the digest of
        its bytes (so a copy of the folder has the same identity).
    """
    p = Path(path)
    if p.is_file():
        return file_sha256(p)
    h = hashlib.sha256()
    for f in sorted(p.glob("part-*.nc")):
        h.update(f.name.encode())
        h.update(bytes.fromhex(file_sha256(f)))
    return h.hexdigest()


def _lock_path(store: Path) -> Path:
    """The writer-lock file of ``store``: ``.<name>.lock`` beside it (the folder itself
    appears only with its first part, and a single-file store has no folder)."""
    return store.parent / f".{store.name}.lock"


class StoreLock:
    """Exclusive writer lock of a run store (:func:`fcntl.flock` on ``.<name>.lock``).

    The holder writes its PID, host and start time into the lock file, so that a
    refused writer can say who holds it. The kernel releases the lock when the holder
    exits or is killed, so a stale lock file is harmless.

    Parameters
    ----------
    store : Path
        The store (folder or file; need not exist yet).
    wait : float
        Seconds to wait for another writer to finish (0: refuse at once,
        ``math.inf``: wait as long as it takes).
    on_wait : callable(str), optional
        Called once with a message when the lock is held by another process and
        ``wait > 0``.

    Raises
    ------
    StoreError
        If another process holds the lock (after ``wait`` seconds).
    """

    #: seconds between attempts while waiting
    poll = 0.2

    def __init__(self, store: Path, wait: float = 0.0,
                 on_wait: Callable[[str], None] | None = None) -> None:
        if not (wait >= 0):
            raise InputError(f"wait_lock must be >= 0 seconds, got {wait!r}")
        self.store = Path(store)
        self.path = _lock_path(self.store)
        self._fh: Any = None
        self._released = False
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            warnings.warn(f"no file locking on this platform: nothing stops two writers "
                          f"of {str(self.store)!r}", RuntimeWarning, stacklevel=3)
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "a+", encoding="utf-8")  # held until release()
        t0, told = time.monotonic(), False
        while True:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                holder = self._holder()
                if time.monotonic() - t0 >= wait:
                    fh.close()
                    waited = f" after waiting {wait:g} s" if wait else ""
                    hint = ("wait for it to finish, or give --wait-lock to wait for it"
                            if not wait else "wait longer (--wait-lock without a value "
                            "waits as long as it takes)")
                    raise StoreError(
                        f"run store {str(self.store)!r} is being written by another "
                        f"process ({holder}){waited}: one writer at a time; {hint}, or "
                        "use another --out") from None
                if not told and on_wait is not None:
                    on_wait(f"run store {str(self.store)!r} is being written by another "
                            f"process ({holder}); waiting for it to finish")
                    told = True
                time.sleep(self.poll)
            except OSError as exc:  # a file system without flock (some network mounts)
                if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
                    fh.close()
                    raise
                warnings.warn(f"cannot lock {str(self.path)!r} ({exc.strerror}): nothing "
                              "stops two writers of this store", RuntimeWarning,
                              stacklevel=3)
                break
        fh.seek(0)
        fh.truncate()
        started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        fh.write(f"pid {os.getpid()} on {socket.gethostname()} since {started}\n")
        fh.flush()
        self._fh = fh

    def _holder(self) -> str:
        try:
            text = self.path.read_text(encoding="utf-8").strip()
        except OSError:
            text = ""
        return text or "PID unknown"

    @property
    def held(self) -> bool:
        """Whether this object holds the lock (or would, where there is no locking)."""
        return not self._released

    def release(self) -> None:
        """Release the lock (idempotent)."""
        self._released = True
        fh, self._fh = self._fh, None
        if fh is not None:
            with contextlib.suppress(OSError):
                fh.truncate(0)
            fh.close()  # closing the descriptor drops the flock


@dataclass
class _Part:
    """One part file of a store folder (``path`` None: not written yet)."""

    first: int
    last: int
    ds: xr.Dataset
    path: Path | None = None

    @property
    def n_runs(self) -> int:
        return int(self.ds.sizes.get("run", 0))


class RunStore:
    """Finished runs of one experiment, backed by a store folder of NetCDF parts.

    Use :meth:`open` (creates or resumes, and takes the store's writer lock) and
    :meth:`close` (releases it), or ``with RunStore.open(...) as store:``.

    Parameters
    ----------
    path : Path
        The store folder.
    attrs : dict
        The experiment's identity and provenance attributes.
    feature_names : sequence of str
        Feature order.
    n_freq : int
        Natural frequencies kept per run.
    parts : sequence
        The parts already written (as :meth:`open` reads them).
    single_file : bool
        The store is an earlier version's single NetCDF file.
    lock : StoreLock, optional
        The writer lock held.
    """

    def __init__(self, path: Path, attrs: dict[str, Any], feature_names: Sequence[str],
                 n_freq: int, parts: Sequence[_Part] = (), single_file: bool = False,
                 lock: StoreLock | None = None) -> None:
        self.path = Path(path)
        self._lock = lock
        self.attrs = dict(attrs)
        self.feature_names = list(feature_names)
        self.n_freq = int(n_freq)
        self._parts: list[_Part] = list(parts)
        #: the store is still one NetCDF file (converted to a folder on the first flush)
        self._single_file = bool(single_file)
        self._done: set[int] = {int(i) for p in self._parts for i in p.ds["run"].values}
        self._pending: list[RunResult] = []

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(cls, path: str | Path, attrs: Mapping[str, Any], feature_names: Sequence[str],
             n_freq: int, *, wait_lock: float = 0.0,
             on_wait: Callable[[str], None] | None = None) -> RunStore:
        """Create a new store or resume an existing one with the same identity.

        ``path`` is a store folder (created on the first flush), or a single-file store
        of an earlier version / :func:`compact_store` (converted to a folder on the first
        flush that adds runs). The store's writer lock (:class:`StoreLock`) is taken
        before anything is read and held until :meth:`close`.

        Parameters
        ----------
        wait_lock : float
            Seconds to wait for another writer of the store to finish (0: refuse at
            once; ``math.inf``: wait as long as it takes).
        on_wait : callable(str), optional
            Told once, with a message naming the holder, when the wait begins.

        Raises
        ------
        StoreError
            If another process writes the store, the path exists but is not a run store
            (or a part of it is corrupt), or it was written for a different deck,
            sampler/model generator version, seed or damage option.
        """
        p = Path(path)
        for k in IDENTITY_KEYS:
            if k not in attrs:
                raise InputError(f"store attrs lack the identity key {k!r}")
        lock = StoreLock(p, wait_lock, on_wait)
        try:
            return cls._open_locked(p, attrs, feature_names, n_freq, lock)
        except BaseException:
            lock.release()
            raise

    @classmethod
    def _open_locked(cls, p: Path, attrs: Mapping[str, Any], feature_names: Sequence[str],
                     n_freq: int, lock: StoreLock) -> RunStore:
        _recover(p)
        if not p.exists():
            return cls(p, dict(attrs), feature_names, n_freq, lock=lock)
        if p.is_dir():
            parts, leftovers = _read_parts(p)
            _remove_leftovers(p, leftovers)
            if not parts:
                return cls(p, dict(attrs), feature_names, n_freq, lock=lock)
            single = False
        else:
            parts = [_Part(0, 0, _read_nc(p), p)]
            single = True
        for part in parts:
            _check_identity(part.ds, attrs, p, part.path)
        ds = parts[-1].ds
        names = [str(v) for v in ds["feature"].values]
        if names != list(feature_names):
            raise StoreError(
                f"refusing to append to {str(p)!r}: its {len(names)} input features differ "
                f"from this run's {len(feature_names)} (different panels or settings)"
            )
        if int(ds.sizes.get("mode", 0)) != int(n_freq):
            raise StoreError(f"refusing to append to {str(p)!r}: it keeps "
                             f"{ds.sizes.get('mode', 0)} natural frequencies, not {n_freq}")
        return cls(p, {**ds.attrs, **attrs}, feature_names, n_freq, parts, single, lock)

    def close(self) -> None:
        """Release the writer lock (pending runs are not written: :meth:`flush` first)."""
        if self._lock is not None:
            self._lock.release()

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ content
    @property
    def done(self) -> set[int]:
        """Run indices already finished (stored or pending)."""
        return self._done | {r.index for r in self._pending}

    @property
    def n_parts(self) -> int:
        """Number of part files on disk (1 for a single-file store)."""
        return sum(p.path is not None for p in self._parts)

    def missing(self, n: int) -> list[int]:
        """Indices ``0..n-1`` not finished yet."""
        d = self.done
        return [i for i in range(n) if i not in d]

    def add(self, results: Iterable[RunResult]) -> None:
        """Queue finished runs (written by :meth:`flush`)."""
        for r in results:
            f = np.asarray(r.features, dtype=float).reshape(-1)
            if f.size != len(self.feature_names):
                raise InputError(f"run {r.index}: {f.size} features, expected "
                                 f"{len(self.feature_names)}")
            self._pending.append(r)

    def dataset(self) -> xr.Dataset:
        """All finished runs (stored + pending), sorted by run index."""
        parts = [p.ds for p in self._parts]
        if self._pending:
            parts.append(self._to_dataset(self._pending))
        if not parts:
            return self._to_dataset([])
        return _combine(parts, self.attrs)

    def _to_dataset(self, rs: Sequence[RunResult]) -> xr.Dataset:
        n, nf, nm = len(rs), len(self.feature_names), self.n_freq
        freqs = np.full((n, nm), np.nan)
        for k, r in enumerate(rs):
            fr = np.asarray(r.natural_frequencies, dtype=float).reshape(-1)[:nm]
            freqs[k, :fr.size] = fr

        def s_arr(vals: Iterable[str]) -> np.ndarray:
            return np.array(list(vals), dtype=object)

        feats = np.array([np.asarray(r.features, float) for r in rs]).reshape(n, nf)
        part = np.full((n, nm), np.nan)
        for k, r in enumerate(rs):
            pa = np.asarray(r.participation, dtype=float).reshape(-1)[:nm]
            if pa.size:
                part[k, :] = 0.0
                part[k, :pa.size] = pa
        classes = sorted({c for r in rs for c in (*r.class_flutter_speed,
                                                 *r.class_flutter_frequency)})
        cls_v = np.full((n, len(classes)), np.nan)
        cls_f = np.full((n, len(classes)), np.nan)
        for k, r in enumerate(rs):
            for j, c in enumerate(classes):
                cls_v[k, j] = r.class_flutter_speed.get(c, np.nan)
                cls_f[k, j] = r.class_flutter_frequency.get(c, np.nan)
        ds = xr.Dataset(
            {
                "features": (("run", "feature"), feats),
                "flutter_speed": ("run", np.array([r.flutter_speed for r in rs], float)),
                "flutter_frequency": ("run", np.array([r.flutter_frequency for r in rs], float)),
                "mechanism": ("run", s_arr(r.mechanism for r in rs)),
                "mechanism_class": ("run", s_arr(r.mechanism_class for r in rs)),
                "critical_mode": ("run", np.array([r.critical_mode for r in rs], np.int64)),
                "divergence_speed": ("run", np.array([r.divergence_speed for r in rs], float)),
                "natural_frequencies": (("run", "mode"), freqs),
                "status": ("run", s_arr(r.status for r in rs)),
                "reason": ("run", s_arr(r.reason for r in rs)),
                "warnings": ("run", s_arr("; ".join(r.warnings) for r in rs)),
                "elapsed": ("run", np.array([r.elapsed for r in rs], float)),
                "class_flutter_speed": (("run", CLASS_DIM), cls_v),
                "class_flutter_frequency": (("run", CLASS_DIM), cls_f),
                "participation": (("run", "mode"), part),
                # float, so that runs of earlier stores (no record) read back as NaN
                "soft": ("run", np.array([float(r.soft) for r in rs], float)),
                "peak_damping": ("run", np.array([r.peak_damping for r in rs], float)),
            },
            coords={
                "run": np.array([r.index for r in rs], np.int64),
                "feature": np.array(self.feature_names, dtype=object),
                "mode": np.arange(1, nm + 1, dtype=np.int64),
                CLASS_DIM: np.array(classes, dtype=object),
            },
            attrs=dict(self.attrs),
        )
        ds["flutter_speed"].attrs["units"] = "deck velocity unit"
        ds["flutter_frequency"].attrs["units"] = "Hz"
        ds["natural_frequencies"].attrs["units"] = "Hz"
        ds["elapsed"].attrs["units"] = "s"
        ds["class_flutter_speed"].attrs["units"] = "deck velocity unit"
        ds["class_flutter_frequency"].attrs["units"] = "Hz"
        ds["participation"].attrs["description"] = (
            "participation of each natural mode in the critical point (sums to 1 over "
            "the modes the flutter solution used; NaN when there is no critical point)")
        return ds

    # ------------------------------------------------------------------ writing
    def flush(self) -> None:
        """Write the pending runs as one new part (atomic), then merge small parts.

        A flush with nothing pending writes nothing, except on a store not on disk yet
        (an empty part then marks the folder as this experiment's store).
        """
        if not self._pending and self._parts:
            return
        if self._lock is not None and not self._lock.held:
            raise StoreError(f"run store {str(self.path)!r} was closed: open it again "
                             "to write")
        if self._single_file:
            self._parts[0].path = _convert_single_file(self.path)
            self._single_file = False
        ds = self._to_dataset(self._pending)
        ds.attrs = _attrs(self.attrs)
        seq = self._parts[-1].last + 1 if self._parts else 0
        new = _Part(seq, seq, ds)
        self._write(new)
        self._parts.append(new)
        self._done |= {r.index for r in self._pending}
        self._pending = []
        while len(self._parts) >= _FAN_IN:
            group = self._parts[-_FAN_IN:]
            if group[0].n_runs > _FAN_IN * max(group[-1].n_runs, 1):
                break
            merged = _Part(group[0].first, group[-1].last,
                           _combine([g.ds for g in group], _attrs(self.attrs)))
            self._write(merged)  # complete before its sources go
            for old in group:
                if old.path is not None:
                    with contextlib.suppress(FileNotFoundError):
                        os.unlink(old.path)
            _fsync_dir(self.path)
            self._parts[-_FAN_IN:] = [merged]

    def _write(self, part: _Part) -> None:
        if not self.path.exists():
            # the folder appears with its first part complete: built aside, renamed
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmpdir = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.", suffix=_NEW_DIR,
                                           dir=self.path.parent))
            try:
                name = write_part(part.ds, tmpdir, part.first, part.last).name
                os.rename(tmpdir, self.path)  # refused if the folder appeared meanwhile
            finally:
                if tmpdir.exists():
                    shutil.rmtree(tmpdir, ignore_errors=True)
            _fsync_dir(self.path.parent)
            part.path = self.path / name
        else:
            part.path = write_part(part.ds, self.path, part.first, part.last)


def _attr(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (int, float, str, np.integer, np.floating)):
        return v
    return str(v)


def _attrs(attrs: Mapping[str, Any]) -> dict[str, Any]:
    """Attributes as NetCDF can store them."""
    return {k: _attr(v) for k, v in attrs.items()}


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        dfd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


@contextlib.contextmanager
def _temp_netcdf(ds: xr.Dataset, folder: Path, name: str) -> Iterator[Path]:
    """``ds`` written (NetCDF4 via h5netcdf) and fsync'ed as a temporary file
    ``.<name>.*.tmp`` in ``folder``; deleted on exit unless moved away."""
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="h5netcdf")
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        yield Path(tmp)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def write_atomic(ds: xr.Dataset, path: str | Path) -> None:
    """Write ``ds`` to ``path`` (NetCDF4 via h5netcdf) so that readers never see a
    partial file.

    Temp file in the same folder, fsync, :func:`os.replace`, fsync dir. An existing
    ``path`` is replaced (store parts use :func:`write_part`, which never replaces).

    Parameters
    ----------
    ds : xarray.Dataset
        What to write.
    path : str or Path
        The file.
    """
    p = Path(path)
    with _temp_netcdf(ds, p.parent, p.name) as tmp:
        os.replace(tmp, p)
        _fsync_dir(p.parent)


def write_part(ds: xr.Dataset, folder: Path, first: int, last: int) -> Path:
    """Write ``ds`` as the part of flushes ``first..last`` in ``folder``, atomically.

    The part is named after its content (:func:`_part_name` with the SHA-256 prefix of
    its bytes) and linked into place with :func:`os.link`, which fails rather than
    replace an existing file, so no part can overwrite another. A file system without
    hard links gets :func:`os.rename` after a check that the name is free.

    Parameters
    ----------
    ds : xarray.Dataset
        The part's runs.
    folder : Path
        The store folder.
    first, last : int
        The flushes the part holds.

    Returns
    -------
    Path
        The part's path.
    """
    with _temp_netcdf(ds, folder, _part_name(first, last)) as tmp:
        dst = folder / _part_name(first, last, _digest(tmp.read_bytes()))
        try:
            os.link(tmp, dst)
        except FileExistsError:
            pass  # the same bytes under the same name: already there
        except OSError as exc:
            if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
                raise
            if not dst.exists():
                os.rename(tmp, dst)
        _fsync_dir(folder)
    return dst


# ---------------------------------------------------------------------- reading
def _read_nc(path: Path, digest: str | None = None, store: Path | None = None) -> xr.Dataset:
    """Read one NetCDF file of a store; with ``digest``, check its bytes first.

    A missing file raises :class:`FileNotFoundError` (a concurrent merge may have
    deleted it: the caller lists the folder again).
    """
    where = f"run store {str(store)!r}: part {path.name}" if store is not None else \
        repr(str(path))
    hint = ("; delete that part and rerun the same 'flutterrisk sample' command (the "
            "resume recomputes its runs)") if store is not None else ""
    try:
        if digest is None:
            with xr.open_dataset(path, engine="h5netcdf") as ds:
                out = ds.load()
        else:
            data = path.read_bytes()
            have = _digest(data)
            if have != digest:
                raise StoreError(
                    f"{where} is corrupt: the SHA-256 of its bytes begins {have[:12]}, its "
                    f"name says {digest[:12]} (the file changed after it was written)"
                    f"{hint}")
            with xr.open_dataset(io.BytesIO(data), engine="h5netcdf") as ds:
                out = ds.load()
    except (StoreError, FileNotFoundError):
        raise
    except Exception as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise StoreError(f"{where} is not a readable run store: {msg}{hint}") from exc
    if "flutter_speed" not in out or "run" not in out.dims:
        raise StoreError(f"{where} is a NetCDF file but not a run store")
    return out


def _part_files(folder: Path) -> list[tuple[int, int, Path, str | None]]:
    """``(first, last, path, digest)`` of the part files of a store folder, sorted by
    flush range (the widest first among those starting at one flush)."""
    found = []
    for f in folder.iterdir():
        m = _PART_RE.match(f.name)
        if m and f.is_file():
            found.append((int(m.group(1)), int(m.group(2)), f, m.group(3)))
    found.sort(key=lambda t: (t[0], -t[1], t[2].name))
    return found


def _read_parts(folder: Path, tries: int = 5) -> tuple[list[_Part], list[Path]]:
    """The parts of a store folder, and the leftovers of interrupted merges.

    A part whose flush range lies inside another's is a merge's source that was not
    deleted yet when its runs are all in the other (it is then left out); any other
    overlap means two writers wrote the folder at once and is refused.
    """
    for attempt in range(tries):
        files = _part_files(folder)
        if not files and any(not f.name.startswith(".") for f in folder.iterdir()):
            raise StoreError(f"{str(folder)!r} is a folder but not a run store "
                             "(no part-*.nc files)")
        try:
            return _sort_parts(folder, [_Part(first, last, _read_nc(f, dig, folder), f)
                                        for first, last, f, dig in files])
        except FileNotFoundError as exc:  # a writer's merge deleted a part meanwhile
            if attempt == tries - 1:
                raise StoreError(f"run store {str(folder)!r}: part {Path(str(exc.filename)).name} "
                                 f"vanished while reading, {tries} times (a writer keeps "
                                 "merging parts); read it again later") from exc
            time.sleep(0.05 * (attempt + 1))
    raise AssertionError("unreachable")  # pragma: no cover


def _sort_parts(folder: Path, parts: Sequence[_Part]) -> tuple[list[_Part], list[Path]]:
    keep: list[_Part] = []
    leftovers: list[Path] = []
    for part in parts:  # sorted by (first, -last)
        if keep and part.last <= keep[-1].last:
            runs = set(part.ds["run"].values.tolist())
            if runs <= set(keep[-1].ds["run"].values.tolist()):
                assert part.path is not None
                leftovers.append(part.path)
                continue
        if keep and part.first <= keep[-1].last:
            a = keep[-1].path.name if keep[-1].path is not None else "?"
            b = part.path.name if part.path is not None else "?"
            raise StoreError(f"store {str(folder)!r}: parts {a} and {b} overlap; the folder "
                             "was not written by one RunStore (two writers at once, on a "
                             "file system without locks?)")
        keep.append(part)
    return keep, leftovers


def _check_identity(ds: xr.Dataset, attrs: Mapping[str, Any], store: Path,
                    part: Path | None) -> None:
    where = "" if part is None or part == store else f" (part {part.name})"
    for k in IDENTITY_KEYS:
        have, want = ds.attrs.get(k), attrs[k]
        if str(have) != str(want):
            raise StoreError(
                f"refusing to append to {str(store)!r}{where}: it was written with "
                f"{k} = {have!r}, this run has {k} = {want!r}; use another --out file "
                "(or delete it)"
            )


def _combine(parts: Sequence[xr.Dataset], attrs: Mapping[str, Any]) -> xr.Dataset:
    """Concatenate per-run datasets along ``run`` (any variables/dims), one entry per
    run index (the first), sorted by run."""
    ds = parts[0] if len(parts) == 1 else xr.concat(
        list(parts), dim="run", data_vars="all", coords="different", compat="equals",
        join="outer")
    _, keep = np.unique(ds["run"].values, return_index=True)
    ds = ds.isel(run=np.sort(keep)).sortby("run")
    ds.attrs = dict(attrs)
    return ds


def _legacy_paths(p: Path) -> tuple[Path, Path]:
    """(backup of the single file, folder being built) of a conversion of ``p``."""
    return p.parent / f".{p.name}.single-file", p.parent / f".{p.name}.folder-tmp"


def _convert_single_file(p: Path) -> Path:
    """Turn the single-file store ``p`` into a store folder whose first part it is;
    returns the part's path.

    Crash-safe: (1) the folder is built complete beside ``p`` (a hard link or copy of
    the file as ``part-000000-000000-<sha256>.nc``, fsync'ed; its checksum protects it
    from then on); (2) ``p`` is renamed to a backup;
    (3) the folder is renamed to ``p``; (4) the backup is deleted. A kill after (2)
    leaves no ``p`` but the backup and the complete folder: readers read the backup and
    the next writer finishes the move (:func:`_recover`).
    """
    backup, tmpdir = _legacy_paths(p)
    if tmpdir.exists():
        shutil.rmtree(tmpdir)
    tmpdir.mkdir()
    dst = tmpdir / _part_name(0, 0, _digest(p.read_bytes()))
    try:
        os.link(p, dst)
    except OSError:
        shutil.copy2(p, dst)
        with open(dst, "rb+") as fh:
            os.fsync(fh.fileno())
    _fsync_dir(tmpdir)
    os.replace(p, backup)
    _fsync_dir(p.parent)
    os.rename(tmpdir, p)
    _fsync_dir(p.parent)
    os.unlink(backup)
    _fsync_dir(p.parent)
    return p / dst.name


def _recover(p: Path) -> None:
    """Finish or undo a conversion interrupted by a kill, delete the temporary folder of
    a first flush that was killed (writers only)."""
    if p.parent.is_dir():
        for d in p.parent.glob(f".{glob.escape(p.name)}.*{_NEW_DIR}"):
            shutil.rmtree(d, ignore_errors=True)
    backup, tmpdir = _legacy_paths(p)
    if not p.exists() and backup.exists():
        if tmpdir.is_dir() and _part_files(tmpdir):
            os.rename(tmpdir, p)
            os.unlink(backup)
        else:
            os.replace(backup, p)
        _fsync_dir(p.parent)
    elif p.is_dir() and backup.exists():
        os.unlink(backup)
    elif p.is_file() and tmpdir.exists():
        shutil.rmtree(tmpdir)


def _remove_leftovers(folder: Path, leftovers: Iterable[Path]) -> None:
    """Delete temporary files of killed writes and sources of interrupted merges (by
    the writer, which holds the lock)."""
    for f in [*leftovers, *(f for f in folder.iterdir()
                            if f.name.startswith(".part-") and f.name.endswith(".tmp"))]:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(f)


def load_store(path: str | Path) -> xr.Dataset:
    """Read a run store (folder of parts, or single NetCDF file) into memory.

    Parameters
    ----------
    path : str or Path
        The store.

    Returns
    -------
    xarray.Dataset
        Its runs, with the experiment's attributes (of the newest part).

    Raises
    ------
    InputError
        If ``path`` does not exist.
    StoreError
        If it is not a run store, or its parts belong to different experiments.
    """
    p = Path(path)
    backup, _ = _legacy_paths(p)
    if not p.exists() and backup.exists():
        p = backup  # a conversion to a folder was interrupted: the file is intact
    if not p.exists():
        raise InputError(f"run store {str(path)!r} not found")
    if not p.is_dir():
        return _read_nc(p)
    parts, _ = _read_parts(p)
    if not parts:
        raise StoreError(f"run store {str(p)!r} is an empty folder")
    newest = parts[-1].ds.attrs
    for part in parts[:-1]:
        for k in IDENTITY_KEYS:
            if str(part.ds.attrs.get(k)) != str(newest.get(k)):
                name = part.path.name if part.path is not None else "?"
                raise StoreError(f"run store {str(p)!r}: part {name} has {k} = "
                                 f"{part.ds.attrs.get(k)}, the newest part {k} = "
                                 f"{newest.get(k)}; parts of different experiments")
    return _combine([q.ds for q in parts], newest)


#: the same as :func:`load_store`
open_store = load_store


def compact_store(src: str | Path, dst: str | Path) -> xr.Dataset:
    """Write the whole run store ``src`` as one NetCDF file ``dst`` (atomically).

    ``dst`` is itself a valid (single-file) run store; ``src`` is left as it is.

    Parameters
    ----------
    src : str or Path
        The run store.
    dst : str or Path
        The NetCDF file to write.

    Returns
    -------
    xarray.Dataset
        The runs written.
    """
    s, d = Path(src), Path(dst)
    if d.exists() and d.resolve() == s.resolve():
        raise InputError(f"compact_store: the output {str(d)!r} is the store itself; "
                         "give another file name")
    if d.is_dir():
        raise InputError(f"compact_store: the output {str(d)!r} is a folder, not a file name")
    ds = load_store(s)
    ds.attrs = _attrs(ds.attrs)
    write_atomic(ds, d)
    return ds
