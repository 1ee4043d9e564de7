"""PettingZoo AEC environments of tdplay's two-player games: ``backgammon_v0`` and ``checkers_v0``.

    from engine.adapters.pettingzoo_env import backgammon_v0
    env = backgammon_v0.env(render_mode="ansi")
    env.reset(seed=1)
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, info = env.last()
        action = None if terminated or truncated else env.action_space(agent).sample(obs["action_mask"])
        env.step(action)

- Agents ``player_0`` / ``player_1`` are the game's players 0 and 1.
- Observations ``{"observation": float32 features, "action_mask": int8 (N,)}``: the features are the
  game's default encoder (backgammon ``tesauro198_v1``, checkers ``checkers32_v1``) of the position
  with the sub-actions played so far this turn; the mask is all zeros for the agent not to act.
- Actions: a fixed ``Discrete(N)`` from the game's codec (``engine.adapters.codec``): backgammon two
  checker moves per action in OpenSpiel's numbering (a double is two actions), checkers one step or
  jump per action. A player keeps ``agent_selection`` until its full play is complete.
- Chance (dice) is sampled inside the env from the generator seeded by ``reset(seed=...)``.
- Rewards only at the end: the game's ``Outcome.returns`` (backgammon 1/2/3 points, checkers 1/0/-1).
- ``render_mode="ansi"``: ``render()`` returns the game's text board.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import AECEnv
from pettingzoo.utils import wrappers

from engine.adapters.codec import Turn, action_mask, codec_for
from engine.game import CHANCE, TERMINAL, IllegalMoveError


class TdplayAECEnv(AECEnv):
    """AEC view of any two-player tdplay game with a codec."""

    metadata = {"render_modes": ["ansi"], "name": "tdplay_v0", "is_parallelizable": False}

    def __init__(self, game_name: str, env_name: str, render_mode: str | None = None, **game_params: Any):
        super().__init__()
        from engine.registry import load_game
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode must be None or 'ansi', not {render_mode!r}")
        self.metadata = dict(self.metadata, name=env_name)
        self.game = load_game(game_name, **game_params)
        self.codec = codec_for(self.game)
        self.encoder = self.game.encoder()
        self.render_mode = render_mode
        self.possible_agents = [f"player_{i}" for i in range(self.game.num_players)]
        self.agents = self.possible_agents[:]
        n = self.codec.num_actions
        self.action_spaces = {a: spaces.Discrete(n) for a in self.possible_agents}
        self.observation_spaces = {a: spaces.Dict({
            "observation": spaces.Box(0.0, np.inf, (self.encoder.size,), np.float32),
            "action_mask": spaces.Box(0, 1, (n,), np.int8)}) for a in self.possible_agents}
        self.np_random, _ = seeding.np_random(None)
        self.state_ = None
        self.turn: Turn | None = None

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    # --- lifecycle ------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        if seed is not None or self.state_ is None:
            self.np_random, _ = seeding.np_random(seed)
        self.agents = self.possible_agents[:]
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self.infos = {a: {} for a in self.agents}
        self._enter(self.codec.initial_state())

    def _enter(self, s) -> None:
        """Move to state ``s``: play out chance, then start the next turn or end the game."""
        g = self.game
        while g.current_player(s) == CHANCE:
            s = g.sample_chance(s, self.np_random)
        self.state_ = s
        p = g.current_player(s)
        if p == TERMINAL:
            self.turn = None
            o = g.outcome(s)
            for i, a in enumerate(self.possible_agents):
                self.rewards[a] = float(o.returns[i])
                self.terminations[a] = True
                self.infos[a] = {"reason": o.reason, "winner": o.winner}
            return
        self.turn = Turn(self.codec, s)
        self.agent_selection = self.possible_agents[p]

    def step(self, action) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        self._cumulative_rewards[agent] = 0.0
        self.rewards = {a: 0.0 for a in self.agents}
        try:
            nxt = self.turn.push(int(action))
        except IllegalMoveError as e:
            raise ValueError(f"{self.metadata['name']}: {e}") from None
        if isinstance(nxt, Turn):
            self.turn = nxt
        else:
            self.infos[agent] = {"move": self.game.format_move(self.state_, nxt)}
            self._enter(self.game.afterstate(self.state_, nxt, check=False))
        self._accumulate_rewards()

    def observe(self, agent: str) -> dict[str, np.ndarray]:
        s = self.turn.partial_state() if self.turn is not None else self.state_
        obs = self.encoder.encode([s])[0].astype(np.float32)
        if self.turn is not None and agent == self.agent_selection:
            mask = action_mask(self.turn.legal_actions(), self.codec.num_actions)
        else:
            mask = np.zeros(self.codec.num_actions, np.int8)
        return {"observation": obs, "action_mask": mask}

    def render(self) -> str | None:
        if self.render_mode is None:
            return None
        if self.turn is None:
            return self.game.render(self.state_)
        text = self.game.render(self.turn.partial_state())
        if self.turn.prefix:
            done = ", ".join(self.codec.action_to_string(self.turn.state, self.turn.prefix[:i], a)
                             for i, a in enumerate(self.turn.prefix))
            text += f"\n played so far this turn: {done}"
        return text

    def close(self) -> None:
        pass


class _EnvFamily:
    """A PettingZoo-style env module: ``env(**kw)`` (wrapped) and ``raw_env(**kw)``."""

    def __init__(self, game_name: str, env_name: str):
        self.game_name, self.env_name = game_name, env_name

    def raw_env(self, render_mode: str | None = None, **game_params: Any) -> TdplayAECEnv:
        return TdplayAECEnv(self.game_name, self.env_name, render_mode=render_mode, **game_params)

    def env(self, render_mode: str | None = None, **game_params: Any):
        e = self.raw_env(render_mode=render_mode, **game_params)
        e = wrappers.AssertOutOfBoundsWrapper(e)
        return wrappers.OrderEnforcingWrapper(e)

    def __repr__(self) -> str:
        return f"<tdplay PettingZoo env {self.env_name}>"


def __getattr__(attr: str) -> _EnvFamily:
    """``<game>_v0`` for every registered two-player game with a fixed-action codec (PettingZoo's module
    naming: ``from engine.adapters.pettingzoo_env import checkers_v0``)."""
    from engine.registry import game_names, load_game
    name, sep, version = attr.rpartition("_")
    if sep and version == "v0" and name in game_names():
        game = load_game(name)
        if game.num_players == 2 and game.codec() is not None:
            return _EnvFamily(name, attr)
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")
