"""tdplay games as Python OpenSpiel games: ``tdplay_backgammon``, ``tdplay_checkers``, ``tdplay_2048``.

Importing this module registers the three games with ``pyspiel``:

    import pyspiel
    import engine.adapters.openspiel_game  # registers the tdplay_* games
    game = pyspiel.load_game("tdplay_checkers", {"rules": "openspiel"})
    pyspiel.random_sim_test(game, num_sims=2, serialize=False, verbose=False)

- Actions are the game's codec ids (``engine.adapters.codec``): backgammon in OpenSpiel's own
  numbering (two checker moves per action, 1352 ids, a double as two actions by the same player),
  checkers one step or jump per action (128 ids), 2048 the four directions.
- Chance nodes are explicit: backgammon's opening roll and every roll (36 ids), 2048's spawns
  (``2 * cell + (0 for a 2, 1 for a 4)``, both opening spawns included).
- Observation tensor: the game's default encoder of the position with this turn's sub-actions
  played (``tesauro198_v1``, ``checkers32_v1``, ``exponents16_v1``); observation string: the board.
- Terminal rewards only (OpenSpiel's MCTS needs them): the game's ``Outcome.returns`` - backgammon's
  points (+-1/2/3), checkers +-1/0, 2048 the final score (the sum of all merges).

A state exposes ``tdplay_state()`` (the tdplay state at the start of the current turn) and
``tdplay_turn()`` (the ``Turn`` in progress, None at chance/terminal nodes).
"""
from __future__ import annotations

from typing import Any

import numpy as np
import pyspiel

from engine.adapters.codec import Turn, codec_for
from engine.game import CHANCE, TERMINAL

# tdplay_<game> -> {"game": its tdplay name, "info": its engine.game.OpenSpielInfo}; filled by _register()
# from every registered game that declares openspiel_info() (and so has a codec)
_SPECS: dict[str, dict[str, Any]] = {}


def _game_type(short_name: str, tg) -> pyspiel.GameType:
    spec = _SPECS[short_name]
    one = tg.num_players == 1
    return pyspiel.GameType(
        short_name=short_name,
        long_name=spec["info"].long_name,
        dynamics=pyspiel.GameType.Dynamics.SEQUENTIAL,
        chance_mode=(pyspiel.GameType.ChanceMode.EXPLICIT_STOCHASTIC if tg.stochastic
                     else pyspiel.GameType.ChanceMode.DETERMINISTIC),
        information=pyspiel.GameType.Information.PERFECT_INFORMATION,
        utility=pyspiel.GameType.Utility.GENERAL_SUM if one else pyspiel.GameType.Utility.ZERO_SUM,
        reward_model=pyspiel.GameType.RewardModel.TERMINAL,   # MCTSBot needs terminal rewards
        max_num_players=tg.num_players,
        min_num_players=tg.num_players,
        provides_information_state_string=True,
        provides_information_state_tensor=False,
        provides_observation_string=True,
        provides_observation_tensor=True,
        parameter_specification=dict(spec["info"].params))


def _tdplay_game(short_name: str, params: dict | None):
    from engine.registry import load_game
    spec = _SPECS[short_name]
    kw = {k: (params or {}).get(k, v) for k, v in spec["info"].params.items()}
    return load_game(spec["game"], **kw)


class TdplayOpenSpielGame(pyspiel.Game):
    """A tdplay game (with its codec) as a pyspiel game; subclassed once per registered name."""

    short_name = ""

    def __init__(self, params: dict | None = None):
        spec = _SPECS[self.short_name]
        self.tdplay_game = _tdplay_game(self.short_name, params)
        self.codec = codec_for(self.tdplay_game)
        self.encoder = self.tdplay_game.encoder()
        tg = self.tdplay_game
        info = pyspiel.GameInfo(
            num_distinct_actions=self.codec.num_actions,
            max_chance_outcomes=self.codec.max_chance_outcomes,
            num_players=tg.num_players,
            min_utility=spec["info"].min_utility,
            max_utility=spec["info"].max_utility,
            utility_sum=None if tg.num_players == 1 else 0.0,
            max_game_length=int(tg.max_game_length * spec["info"].actions_per_move + 24))
        super().__init__(_game_type(self.short_name, tg), info, dict(params or {}))

    def new_initial_state(self) -> "TdplayOpenSpielState":
        return TdplayOpenSpielState(self)

    def state_at(self, s, prefix: tuple[int, ...] = ()) -> "TdplayOpenSpielState":
        """A pyspiel state at tdplay state ``s`` (after this turn's sub-actions ``prefix``)."""
        st = TdplayOpenSpielState(self)
        st._enter(s)
        for a in prefix:
            st.apply_action(int(a))
        return st

    def make_py_observer(self, iig_obs_type=None, params=None):
        if iig_obs_type is None or (iig_obs_type.public_info and not iig_obs_type.perfect_recall):
            return _Observer(self, params)
        from open_spiel.python.observation import IIGObserverForPublicInfoGame
        return IIGObserverForPublicInfoGame(iig_obs_type, params)


class _Shared:
    """What every state of one game shares; never copied when OpenSpiel clones a state, and
    pickled (OpenSpiel serialises Python states by pickling them) as the game's name and params."""

    def __init__(self, game: TdplayOpenSpielGame):
        self.tg, self.codec, self.encoder = game.tdplay_game, game.codec, game.encoder
        self.key = (game.short_name, tuple(sorted(game.get_parameters().items())))
        _SHARED.setdefault(self.key, self)

    def __deepcopy__(self, memo):
        return self

    def __reduce__(self):
        return (_shared_by_key, (self.key,))


_SHARED: dict[tuple, _Shared] = {}


def _shared_by_key(key: tuple) -> _Shared:
    if key not in _SHARED:
        pyspiel.load_game(key[0], dict(key[1])).new_initial_state()
    return _SHARED[key]


class TdplayOpenSpielState(pyspiel.State):
    def __init__(self, game: TdplayOpenSpielGame):
        super().__init__(game)
        self._shared = game.__dict__.setdefault("_shared", _Shared(game))
        self._s = self._shared.codec.initial_state()
        self._turn: Turn | None = None
        self._player = 0
        self._returns = [0.0] * game.tdplay_game.num_players
        self._enter(self._s)

    def _enter(self, s) -> None:
        tg = self._shared.tg
        self._s = s
        p = tg.current_player(s)
        self._turn = None
        if p == TERMINAL:
            self._player = pyspiel.PlayerId.TERMINAL
            self._returns = [float(r) for r in tg.outcome(s).returns]
        elif p == CHANCE:
            self._player = pyspiel.PlayerId.CHANCE
        else:
            self._player = p
            self._turn = Turn(self._shared.codec, s)

    # --- the pyspiel API ---------------------------------------------------------------------------
    def current_player(self) -> int:
        return self._player

    def is_terminal(self) -> bool:
        return self._player == pyspiel.PlayerId.TERMINAL

    def _legal_actions(self, player: int) -> list[int]:
        return self._turn.legal_actions() if self._turn is not None else []

    def chance_outcomes(self) -> list[tuple[int, float]]:
        if self._player != pyspiel.PlayerId.CHANCE:
            return []
        return self._shared.codec.chance_actions(self._s)

    def _apply_action(self, action: int) -> None:
        sh = self._shared
        if self._player == pyspiel.PlayerId.CHANCE:
            self._enter(sh.codec.apply_chance_id(self._s, int(action)))
            return
        nxt = self._turn.push(int(action))
        if isinstance(nxt, Turn):
            self._turn = nxt
            return
        self._enter(sh.tg.afterstate(self._s, nxt, check=False))

    def _action_to_string(self, player: int, action: int) -> str:
        if player == pyspiel.PlayerId.CHANCE:
            return self._shared.codec.chance_to_string(self._s, int(action))
        if self._turn is not None:
            return self._turn.action_to_string(int(action))
        return str(action)

    def rewards(self) -> list[float]:   # terminal rewards only
        return list(self._returns)

    def returns(self) -> list[float]:
        return list(self._returns)

    def __str__(self) -> str:
        return self._shared.tg.render(self.partial_state())

    # --- tdplay views ------------------------------------------------------------------------------
    def partial_state(self):
        return self._turn.partial_state() if self._turn is not None else self._s

    def tdplay_state(self):
        return self._s

    def tdplay_turn(self) -> Turn | None:
        return self._turn


class _Observer:
    """PyObserver: the game's encoder features as the tensor, the board as the string."""

    def __init__(self, game: TdplayOpenSpielGame, params):
        if params:
            raise ValueError(f"observation parameters not supported; passed {params}")
        self.encoder = game.encoder
        self.tensor = np.zeros(self.encoder.size, np.float32)
        self.dict = {"observation": self.tensor}

    def set_from(self, state: TdplayOpenSpielState, player: int) -> None:
        self.tensor[:] = self.encoder.encode([state.partial_state()])[0]

    def string_from(self, state: TdplayOpenSpielState, player: int) -> str:
        return str(state)


def _register() -> None:
    """Register ``tdplay_<name>`` with pyspiel for every tdplay game that declares ``openspiel_info()``."""
    from engine.registry import game_names, load_game
    names = set(pyspiel.registered_names())
    for name in game_names():
        short_name = f"tdplay_{name}"
        if short_name in names or short_name in _SPECS:
            continue
        tg = load_game(name)
        info = tg.openspiel_info() if hasattr(tg, "openspiel_info") else None
        if info is None:
            continue
        _SPECS[short_name] = {"game": name, "info": info}
        cls = type(f"TdplayGame_{name}", (TdplayOpenSpielGame,), {"short_name": short_name})
        globals()[cls.__name__] = cls
        pyspiel.register_game(_game_type(short_name, tg), cls)


_register()
