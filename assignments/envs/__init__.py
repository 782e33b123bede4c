"""The kit's environments: the lecture's grid worlds and the k-armed testbed."""

from assignments.envs.bandit import BanditBatch, TenArmedTestbedEnv
from assignments.envs.gridworld import (
    ACTIONS,
    TERMINAL_LABEL,
    CrossEnv,
    GridLayout,
    GridWorld4x3Env,
    GridWorldEnv,
)

__all__ = [
    "ACTIONS",
    "TERMINAL_LABEL",
    "BanditBatch",
    "CrossEnv",
    "GridLayout",
    "GridWorld4x3Env",
    "GridWorldEnv",
    "TenArmedTestbedEnv",
]
