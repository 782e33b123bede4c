"""assignments.seeding: one seed -> one reproducible Generator, global state untouched."""

import random

import numpy as np
import pytest
from gymnasium.utils import seeding as gym_seeding

from assignments.seeding import make_rng, np_random, spawn


def test_np_random_matches_gymnasium():
    ours, used = np_random(42)
    theirs, their_used = gym_seeding.np_random(42)
    assert used == their_used == 42
    np.testing.assert_array_equal(ours.random(5), theirs.random(5))


def test_same_seed_same_stream_and_none_is_repeatable():
    assert np_random(3)[0].integers(1_000_000) == np_random(3)[0].integers(1_000_000)
    assert np_random(3)[0].random() != np_random(4)[0].random()
    rng, used = np_random(None)
    np.testing.assert_array_equal(rng.random(3), np_random(used)[0].random(3))


def test_make_rng():
    rng = np.random.default_rng(0)
    assert make_rng(rng) is rng
    np.testing.assert_array_equal(make_rng(7).random(3), np_random(7)[0].random(3))


@pytest.mark.parametrize("seed", [-1, 1.5, "0"])
def test_bad_seed_raises(seed):
    with pytest.raises(ValueError, match="seed"):
        np_random(seed)


def test_spawn_is_reproducible_and_independent():
    a, b = spawn(5, 3), spawn(5, 3)
    draws = [g.random(4) for g in a]
    for g, d in zip(b, draws, strict=True):
        np.testing.assert_array_equal(g.random(4), d)
    assert len({tuple(d) for d in draws}) == 3


def test_global_random_state_untouched():
    # reading the legacy global state is the point here, hence the noqa
    np_state, py_state = np.random.get_state()[1].copy(), random.getstate()  # noqa: NPY002
    np_random(1)[0].random(10)
    make_rng(None).random(10)
    [g.random() for g in spawn(2, 4)]
    assert np.array_equal(np.random.get_state()[1], np_state)  # noqa: NPY002
    assert random.getstate() == py_state
