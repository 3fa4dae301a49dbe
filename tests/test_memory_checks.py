"""Sizes whose memory estimate exceeds the machine are refused before anything is
allocated (issue 21: ``life.lives = 99999999999999999`` gave a MemoryError traceback)."""

from __future__ import annotations

import time

import pytest

from flutterrisk.checks import check_memory, format_bytes, memory_limit
from flutterrisk.errors import InputError


def test_format_bytes() -> None:
    assert format_bytes(512) == "512 B"
    assert format_bytes(3 * 2**30) == "3 GiB"
    assert format_bytes(1.5 * 2**20) == "1.5 MiB"
    assert format_bytes(4.9e15) == "4.5e+03 TiB"  # 4.9e15 / 2**40 = 4457


def test_check_memory_names_the_size_the_estimate_and_the_limit() -> None:
    check_memory("n = 10", 100.0, "10 x 10 B", limit=100)  # at the limit: accepted
    with pytest.raises(InputError) as exc:
        check_memory("n = 11", 110.0, "11 x 10 B", limit=100)
    assert str(exc.value) == ("n = 11 needs about 110 B of memory (11 x 10 B), more than "
                              "this machine's 100 B; use a smaller size")


def test_memory_limit_is_the_machine() -> None:
    limit = memory_limit()
    assert limit is not None and 2**28 < limit < 2**50  # 256 MiB .. 1 PiB


def test_simulate_lives_refuses_before_allocating() -> None:
    from flutterrisk.life.simulate import simulate_lives

    t0 = time.perf_counter()
    with pytest.raises(InputError, match=r"^n_lives = 100000000000000000 needs about "
                                         r"4\.4e\+03 TiB of memory \(1\.22e\+13 "
                                         r"random-stream blocks of 8192 lives x 400 B\)"):
        simulate_lives(n_lives=99999999999999999, rng=0)
    assert time.perf_counter() - t0 < 5.0  # refused up front, not after spawning seeds


def test_simulate_lives_counts_kept_lives() -> None:
    from flutterrisk.life.simulate import memory_estimate

    nbytes, how = memory_estimate(8192 * 10, keep_lives=True)
    assert nbytes == 10 * 400 + 8192 * 10 * 96  # 10 blocks + 6 arrays x 8 B, twice
    assert how.endswith("+ 96 B per kept life")


def test_simulate_flight_tests_refuses_before_allocating() -> None:
    from flutterrisk.reliability.flight_tests import simulate_flight_tests

    with pytest.raises(InputError, match=r"^n_fleets x n_aircraft = 1000000 x 1000000 needs "
                                         r"about 29.1 TiB of memory \(4 arrays of 1000000 "
                                         r"fleets x 1000000 aircraft x 8 B\)"):
        simulate_flight_tests("metal_unconservative", 10**6, 10**6, rng=0)
