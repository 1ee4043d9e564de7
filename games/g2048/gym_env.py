"""Gymnasium environment for 2048: ``tdplay/2048-v0`` (registered when this module is imported).

    import gymnasium as gym
    import games.g2048.gym_env  # registers tdplay/2048-v0
    env = gym.make("tdplay/2048-v0", render_mode="ansi")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(info["action_mask"].argmax())

- Actions ``Discrete(4)``: 0 = up, 1 = right, 2 = down, 3 = left.
- Observation: the 16 tile exponents as an int8 ``(4, 4)`` array (0 = empty, 1 = a 2, ..., 15 =
  32768), row-major from the top left.
- Reward: the merge score of the move (the sum of the merged tiles).
- ``terminated`` when no move is legal; never truncated (wrap with ``TimeLimit`` if needed).
- ``info["action_mask"]``: int8 (4,) of the legal moves. An illegal move (one that changes nothing)
  leaves the board as it is, gives reward 0, spawns no tile and sets ``info["illegal"] = True``.
- Tiles spawn from the generator seeded by ``reset(seed=...)``; ``info["score"]`` is the total.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from games.g2048 import kernels as B
from games.g2048.game import G2048, G2048State

ENV_ID = "tdplay/2048-v0"


class G2048Env(gym.Env):
    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None):
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode must be None or 'ansi', not {render_mode!r}")
        self.render_mode = render_mode
        self.game = G2048()
        self.action_space = spaces.Discrete(4)
        self.observation_space = spaces.Box(0, B.MAX_EXP, (4, 4), np.int8)
        self.state: G2048State | None = None

    def _obs(self) -> np.ndarray:
        return np.asarray(B.cells(self.state.board), np.int8).reshape(4, 4)

    def _info(self, **extra) -> dict:
        mask = np.zeros(4, np.int8)
        mask[self.game.legal_moves(self.state)] = 1
        return {"action_mask": mask, "score": int(self.state.score), **extra}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = self.game.new_initial_state(self.np_random)
        return self._obs(), self._info()

    def step(self, action):
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        a = int(action)
        if not self.action_space.contains(a):
            raise ValueError(f"action {action!r} is not in Discrete(4)")
        g, s = self.game, self.state
        if a not in g.legal_moves(s):
            return self._obs(), 0.0, g.current_player(s) < 0, False, self._info(illegal=True)
        reward = float(g.move_reward(s, a))
        self.state = g.sample_chance(g.afterstate(s, a, check=False), self.np_random)
        terminated = g.outcome(self.state) is not None
        return self._obs(), reward, terminated, False, self._info(illegal=False)

    def render(self) -> str | None:
        if self.render_mode == "ansi" and self.state is not None:
            return self.game.render(self.state)
        return None


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="games.g2048.gym_env:G2048Env")
