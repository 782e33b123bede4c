"""assignments.mdp: toy-text P -> P[s, a, s'] and R[s, a, s'] arrays."""

import gymnasium as gym
import numpy as np
import pytest

import assignments  # noqa: F401  (registers the kit's environments)
from assignments.mdp import model_arrays, model_from_env, terminal_mask


def _value_iteration(P, R, gamma, tol=1e-12, max_sweeps=100_000):
    """Independent value iteration on the arrays (terminal rows are zero)."""
    V = np.zeros(P.shape[0])
    for _ in range(max_sweeps):
        V_new = np.einsum("sat,sat->sa", P, R + gamma * V[None, None, :]).max(axis=1)
        if np.max(np.abs(V_new - V)) < tol:
            return V_new
        V = V_new
    raise RuntimeError("value iteration did not converge")


def _check_structure(P, R, terminal):
    assert P.dtype == np.float64 and R.dtype == np.float64
    assert np.all(P[terminal] == 0.0) and np.all(R[terminal] == 0.0)
    np.testing.assert_allclose(P[~terminal].sum(axis=2), 1.0, atol=1e-12)
    assert np.all(R[P == 0.0] == 0.0)


@pytest.mark.parametrize("map_name, n", [("4x4", 16), ("8x8", 64)])
def test_frozen_lake_arrays(map_name, n):
    env = gym.make("FrozenLake-v1", map_name=map_name)  # is_slippery=True by default
    P, R = model_from_env(env)
    assert P.shape == R.shape == (n, 4, n)
    terminal = terminal_mask(env.unwrapped.P)
    desc = env.unwrapped.desc.flatten()
    np.testing.assert_array_equal(terminal, np.isin(desc, [b"H", b"G"]))
    _check_structure(P, R, terminal)
    if map_name == "4x4":
        # P[0][0] lists s'=0 twice (slip west and north both bump): merged to 2/3
        assert [s2 for _, s2, _, _ in env.unwrapped.P[0][0]] == [0, 0, 4]
        assert P[0, 0, 0] == pytest.approx(2 / 3) and P[0, 0, 4] == pytest.approx(1 / 3)
        assert R[14, 2, 15] == 1.0 and R[14, 2, 10] == 0.0


@pytest.mark.parametrize("gamma, expected", [(0.9, 0.0689), (0.99, 0.5420)])
def test_frozen_lake_optimal_start_value(gamma, expected):
    P, R = model_from_env(gym.make("FrozenLake-v1"))
    V = _value_iteration(P, R, gamma)
    assert round(V[0], 4) == expected
    assert np.all(V[terminal_mask(gym.make("FrozenLake-v1").unwrapped.P)] == 0.0)


def test_cliff_walking_terminal_rows_are_zero():
    env = gym.make("CliffWalking-v1")
    raw = env.unwrapped.P
    assert raw[47][0][0][1:] == (35, -1, False)  # Gymnasium lets the goal move on
    P, R = model_from_env(env)
    terminal = terminal_mask(raw)
    assert P.shape == (48, 4, 48) and np.flatnonzero(terminal).tolist() == [47]
    _check_structure(P, R, terminal)
    assert R[36, 1, 36] == -100.0  # stepping into the cliff: back to the start
    V = _value_iteration(P, R, gamma=1.0)
    assert V[36] == pytest.approx(-13.0) and V[47] == 0.0


def test_grid_worlds_arrays():
    for env_id, n in [("rlcourse/GridWorld4x3-v0", 12), ("rlcourse/Cross-v0", 6)]:
        env = gym.make(env_id)
        P, R = model_from_env(env)
        terminal = terminal_mask(env.unwrapped.P)
        assert P.shape == (n, 4, n) and np.flatnonzero(terminal).tolist() == [n - 1]
        _check_structure(P, R, terminal)


def test_duplicates_are_merged_with_weighted_mean_reward():
    P = {
        0: {0: [(0.25, 1, 1.0, False), (0.5, 1, 3.0, False), (0.25, 0, -1.0, False)]},
        1: {0: [(1.0, 2, 5.0, True)]},
        2: {0: [(1.0, 2, 0.0, True)]},
    }
    P_arr, R_arr = model_arrays(P)
    assert P_arr[0, 0].tolist() == [0.25, 0.75, 0.0]
    assert R_arr[0, 0, 1] == pytest.approx((0.25 * 1.0 + 0.5 * 3.0) / 0.75)
    assert R_arr[0, 0, 0] == -1.0 and R_arr[0, 0, 2] == 0.0
    assert R_arr[1, 0, 2] == 5.0 and np.all(P_arr[2] == 0.0)
    # expected reward r(s, a) = sum_s' P R
    assert (P_arr[0, 0] * R_arr[0, 0]).sum() == pytest.approx(0.25 + 1.5 - 0.25)
    assert terminal_mask(P).tolist() == [False, False, True]


def test_lists_numpy_scalars_and_explicit_sizes():
    absorbing = [(1.0, 1, 0, True)]
    P = [[[(1.0, np.int64(1), np.int64(-1), False)], [(1.0, 0, 0, False)]], [absorbing, absorbing]]
    P_arr, R_arr = model_arrays(P, n_states=2, n_actions=2)
    assert P_arr.shape == (2, 2, 2) and R_arr[0, 0, 1] == -1.0 and P_arr[0, 1, 0] == 1.0
    with pytest.raises(ValueError, match="no entry for action 1"):
        model_arrays([P[0], [absorbing]])  # two actions in state 0, one in state 1


def test_zero_probability_termination_does_not_make_terminal():
    P = {0: {0: [(1.0, 0, 0.0, False), (0.0, 1, 0.0, True)]}, 1: {0: [(1.0, 0, 0.0, False)]}}
    assert terminal_mask(P).tolist() == [False, False]


GOOD = {0: {0: [(1.0, 1, 0.0, True)]}, 1: {0: [(1.0, 1, 0.0, True)]}}


@pytest.mark.parametrize(
    "P, kwargs, match",
    [
        ({0: {0: [(0.9, 0, 0.0, False)]}}, {}, "sum to"),
        ({0: {0: [(1.0, 3, 0.0, False)]}}, {}, "s_next"),
        ({0: {0: [(1.2, 0, 0.0, False), (-0.2, 0, 0.0, False)]}}, {}, "probability"),
        ({0: {0: [(1.0, 0, 0.0)]}}, {}, "entries"),
        ({0: {0: []}}, {}, "non-empty"),
        ({0: {0: [(1.0, 0, float("nan"), False)]}}, {}, "reward"),
        ({0: {0: [(1.0, 0, 0.0, "yes")]}}, {}, "terminated"),
        ({"a": {0: [(1.0, 0, 0.0, False)]}}, {}, "ints"),
        ({1: {0: [(1.0, 0, 0.0, False)]}}, {}, "outside"),
        ({}, {}, "empty"),
        (GOOD, {"n_states": 3}, "no entry for state"),
        (GOOD, {"n_actions": 2}, "no entry for action"),
        ({0: {5: [(1.0, 0, 0.0, False)]}}, {"n_actions": 1}, "action 5"),
        (42, {}, "dict"),
    ],
)
def test_bad_P_raises_value_error(P, kwargs, match):
    with pytest.raises(ValueError, match=match):
        model_arrays(P, **kwargs)


def test_model_from_env_needs_a_model():
    with pytest.raises(ValueError, match="no model"):
        model_from_env(gym.make("rlcourse/TenArmedTestbed-v0"))
    with pytest.raises(ValueError, match="Discrete"):
        model_from_env(gym.make("CartPole-v1"))


def test_known_bad_conversion_is_caught():
    # known-bad: converting CliffWalking without zeroing the terminal rows keeps the goal's
    # -1 self-loops, and the start value of the optimal policy is then wrong.
    raw = gym.make("CliffWalking-v1").unwrapped.P
    naive_P, naive_R = np.zeros((48, 4, 48)), np.zeros((48, 4, 48))
    for s in raw:
        for a in raw[s]:
            for p, s2, r, _ in raw[s][a]:
                naive_P[s, a, s2] += p
                naive_R[s, a, s2] = r
    P, R = model_arrays(raw)
    good, bad = _value_iteration(P, R, 0.9)[36], _value_iteration(naive_P, naive_R, 0.9)[36]
    assert good == pytest.approx(-(1 - 0.9**13) / (1 - 0.9))
    assert bad != pytest.approx(good)
