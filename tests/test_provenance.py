"""The shared provenance helpers (issue 26, "one place per concept"): file hash, store
hash, library versions, the surrogate split and the figure writer, each defined once."""

from __future__ import annotations

import hashlib
import platform
import shutil
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from flutterrisk import __version__
from flutterrisk.errors import InputError
from flutterrisk.provenance import file_sha256, library_versions
from flutterrisk.surrogates.data import holdout_split
from flutterrisk.virtual_tests.store import store_sha256


def test_file_sha256_is_the_sha256_of_the_bytes(tmp_path: Path) -> None:
    # FIPS 180-2 appendix B.1: SHA-256("abc")
    p = tmp_path / "abc.txt"
    p.write_bytes(b"abc")
    assert file_sha256(p) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    # larger than one read block (1 MiB): the digest of the whole content
    big = tmp_path / "big.bin"
    data = np.random.default_rng(0).bytes((1 << 20) + 12345)
    big.write_bytes(data)
    assert file_sha256(str(big)) == hashlib.sha256(data).hexdigest()


def test_store_sha256_of_a_file_and_of_a_folder(tmp_path: Path) -> None:
    one = tmp_path / "runs.nc"
    one.write_bytes(b"a single-file store")
    assert store_sha256(one) == file_sha256(one)
    folder = tmp_path / "runs"
    folder.mkdir()
    (folder / "part-000000-000000.nc").write_bytes(b"first")
    (folder / "part-000001-000001.nc").write_bytes(b"second")
    (folder / "notes.txt").write_bytes(b"not a part")
    h = hashlib.sha256()
    for name, body in (("part-000000-000000.nc", b"first"), ("part-000001-000001.nc", b"second")):
        h.update(name.encode())
        h.update(hashlib.sha256(body).digest())
    assert store_sha256(folder) == h.hexdigest()
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    assert store_sha256(copy) == store_sha256(folder)
    (copy / "part-000001-000001.nc").write_bytes(b"edited")
    assert store_sha256(copy) != store_sha256(folder)


def test_library_versions_order_keys_and_missing() -> None:
    v = library_versions(["numpy", ("scikit-learn", "sklearn"), "no-such-distribution-x"],
                         python=True)
    assert list(v) == ["python", "flutterrisk", "numpy", "sklearn", "no-such-distribution-x"]
    assert v["python"] == platform.python_version() and v["flutterrisk"] == __version__
    assert v["numpy"] == metadata.version("numpy")
    assert v["sklearn"] == metadata.version("scikit-learn")
    assert v["no-such-distribution-x"] is None
    assert list(library_versions([])) == ["flutterrisk"]


def test_holdout_split_is_one_seeded_permutation() -> None:
    tr, te = holdout_split(20, 0.25, 3)
    perm = np.random.default_rng(3).permutation(20)
    assert te.tolist() == sorted(perm[:5].tolist()) and tr.tolist() == sorted(perm[5:].tolist())
    with pytest.raises(InputError, match="holdout must be in"):
        holdout_split(20, 1.2, 0)
    with pytest.raises(InputError, match="at least 2 of each"):
        holdout_split(4, 0.1, 0)
    with pytest.raises(InputError, match=r"30 usable runs: holdout = 0\.02 leaves 29 to train"):
        holdout_split(30, 0.02, 0, what="run store")


def test_save_figure_writes_and_closes(tmp_path: Path) -> None:
    from flutterrisk.flutter.plotting import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    out = save_figure(fig, tmp_path / "f.png")
    assert out == tmp_path / "f.png" and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert fig.number not in plt.get_fignums()
