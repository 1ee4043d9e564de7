"""Backgammon with the doubling cube (money play): ``backgammon:cube=money``.

The checker rules are ``game.Backgammon``'s; this game adds the cube around them, as a money game is
played:

* **Doubling**: a player whose turn it is, before rolling, may double when the cube is centred or
  theirs (``CubeAction("double")``) or roll (``CubeAction("roll")``). The opening roll is played
  without a cube decision. The opponent then takes (``take``: the cube doubles and becomes theirs)
  or passes (``pass``, also ``drop``: the game ends and the doubler wins the cube's value before the
  double). Beavers are not played.
* **Result**: a finished game scores its single / gammon / backgammon points times the cube. With the
  **Jacoby rule** (on by default, ``jacoby=false`` to play without it) gammons and backgammons count
  as single games while the cube has not been turned. A pass scores the cube value, reason
  ``"dropped"``.
* **States** (``CubeState``): the checker position ``pos`` (a ``game.State``), the cube value, its
  owner (``CENTRED`` or the player) and the phase: ``PLAY`` (the position's own chance node or
  checker decision), ``DECIDE`` (the player to roll decides about the cube) or ``OFFERED`` (the
  opponent decides take or pass); ``dropped`` is the player who passed.
* **Text**: ``POSITIONID:MATCHID``, GNU Backgammon's pair (``matchid``): the match ID carries the
  cube, its owner, the dice, whose turn it is, a double offered and the game state. A chance node
  right after a "roll" decision adds ``:roll``; the opening is ``POSITIONID:open`` as in the cubeless
  game, and a cubeless position text (``ID[:DICE][:PLAYER]``) is read with the cube centred at 1.
* **Moves**: checker plays as in the cubeless game; ``double``, ``roll``, ``take``, ``pass`` (also
  ``redouble``, ``no double``, ``drop``) at the cube's decisions.

Agents (``CubefulBackgammon.agents``): every backgammon agent kind plays here. ``td``, ``pubeval``
and ``gnubg`` play the checkers as they do without the cube, and take cube decisions by ``cube=``:
``janowski`` (default for ``td`` and ``gnubg``) applies Janowski's money formulas (``cube.py``) to the
agent's own cubeless chances of the position before the roll: ``td`` at ply 1 the net's value, at
ply 2 the average over the 21 rolls of its best reply (the 2-ply backup), at ply 3 the average over
the 21 rolls of the 2-ply search's best play valued by its own 2-ply backup; ``gnubg`` gnubg's
cubeless evaluation at its ply; ``cube=none`` (default for ``pubeval``, which has no chances)
never doubles and always takes. ``random`` and ``human`` choose among the legal decisions as for
any move.

**Score-aware checker play** (matches): a ``td`` agent on the fast search values every position of
its search, at every ply, by player 0's match-winning chance after the game at the state's score and
cube (``match.equity_weights``, normalised so that a single win is +1 and a single loss -1, the
cube dead), not by money equity: at double match point a gammon is worth no more than a single win,
in the Crawford game the trailer plays for gammons. Its cube chances at 2 and 3 plies choose the
replies the same way. ``score_aware=false`` plays money checker play in a match (for comparison).
``pubeval`` and ``gnubg`` (gnubg-nn chooses its plays cubeless) play money checker play.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from engine.game import CHANCE, TERMINAL, GameBase, IllegalMoveError, InvalidPositionError, Outcome, TdplayError

from .game import OPENING, Backgammon, Move, State, rows_of

CENTRED = -1
PLAY, DECIDE, OFFERED = 0, 1, 2
MAX_CUBE = 1 << 15             # the largest value the match ID can hold


@dataclass(frozen=True, slots=True)
class CubeAction:
    """A cube decision: ``double`` or ``roll`` before the roll, ``take`` or ``pass`` after a double."""
    name: str

    def __repr__(self) -> str:
        return f"CubeAction({self.name})"


DOUBLE, ROLL, TAKE, PASS = CubeAction("double"), CubeAction("roll"), CubeAction("take"), CubeAction("pass")
_WORDS = {DECIDE: {"double": DOUBLE, "d": DOUBLE, "redouble": DOUBLE, "roll": ROLL, "r": ROLL,
                   "no double": ROLL, "nodouble": ROLL, "no redouble": ROLL},
          OFFERED: {"take": TAKE, "t": TAKE, "accept": TAKE, "pass": PASS, "drop": PASS, "p": PASS,
                    "reject": PASS}}


@dataclass(frozen=True, slots=True)
class CubeState:
    pos: State
    cube: int = 1
    owner: int = CENTRED
    phase: int = PLAY
    dropped: int = -1
    score: tuple[int, int] = (0, 0)     # match play: points of players 0 and 1 before this game
    crawford: bool = False              # match play: this game is the Crawford game (no cube)

    # the checker position's fields, so that code reading a position reads this one alike
    @property
    def board(self) -> bytes:
        return self.pos.board

    @property
    def turn(self) -> int:
        return self.pos.turn

    @property
    def dice(self) -> tuple[int, int] | None:
        return self.pos.dice

    def rows(self) -> np.ndarray:
        return self.pos.rows()


def may_double(cube: int, owner: int, player: int) -> bool:
    """Whether ``player`` may offer the cube: centred or theirs, and below the largest value."""
    return owner in (CENTRED, player) and cube < MAX_CUBE


class CubefulBackgammon(GameBase):
    name = "backgammon"
    num_players = 2
    stochastic = True
    max_game_length = 3 * Backgammon.max_game_length
    plugins = {
        "records": "games.backgammon.records:EXPORTS",      # Jellyfish .mat with the cube's actions
        "terminal": "games.backgammon.terminal:CubefulTerminal",
    }

    def __init__(self, jacoby: bool = True, match_length: int = 0) -> None:
        self.base = Backgammon()
        self.match_length = int(match_length)
        if self.match_length < 0 or self.match_length > 25:
            raise TdplayError(f"backgammon: match={match_length}: a match is 1 to 25 points (0: money play)")
        self.jacoby = bool(jacoby) and not self.match_length      # the Jacoby rule is a money-play rule
        self.max_game_length = 3 * Backgammon.max_game_length * max(1, 2 * self.match_length)

    # --- construction -------------------------------------------------------------------------
    def new_initial_state(self, rng: np.random.Generator | None = None) -> CubeState:
        return CubeState(self.base.new_initial_state(rng))

    def may_double(self, s: CubeState, player: int) -> bool:
        """Whether ``player`` may offer the cube in ``s``: centred or theirs, not in the Crawford game."""
        return may_double(s.cube, s.owner, player) and not s.crawford

    def _after_play(self, pos: State, s: CubeState) -> CubeState:
        """The state once a checker play (or the opening roll) has left ``pos`` in game ``s``: the
        next cube decision, the dice, or, in a match, the next game once this one is over."""
        nxt = CubeState(pos, s.cube, s.owner, PLAY, score=s.score, crawford=s.crawford)
        if self.base.current_player(pos) == TERMINAL:
            o = self.base.outcome(pos)
            return self._game_over(nxt, o.winner, int(abs(o.returns[0])) * s.cube)
        if self.base.current_player(pos) == CHANCE and pos.turn != OPENING and self.may_double(nxt, pos.turn):
            return CubeState(pos, s.cube, s.owner, DECIDE, score=s.score, crawford=s.crawford)
        return nxt

    def _game_over(self, end: CubeState, winner: int, points: int) -> CubeState:
        """``end`` (a finished position or a passed double) in money play; in a match, the opening of
        the next game with the points added (the Crawford game when a side has just reached
        1-away), or ``end`` itself when the points win the match."""
        L = self.match_length
        if not L:
            return end
        score = list(end.score)
        score[winner] += points
        if score[winner] >= L:
            return end
        was_one = L - 1 in end.score
        crawford = (L - 1 in score) and not was_one
        return CubeState(self.base.new_initial_state(), 1, CENTRED, PLAY, score=(score[0], score[1]),
                         crawford=crawford)

    def post_crawford(self, s: CubeState) -> bool:
        """A game after the Crawford game: a side is 1-away and this is not the Crawford game."""
        return bool(self.match_length) and (self.match_length - 1 in s.score) and not s.crawford

    # --- protocol ------------------------------------------------------------------------------
    def current_player(self, s: CubeState) -> int:
        if s.dropped >= 0:
            return TERMINAL
        p = self.base.current_player(s.pos)
        if p == TERMINAL:
            return TERMINAL
        if s.phase == DECIDE:
            return s.pos.turn
        if s.phase == OFFERED:
            return 1 - s.pos.turn
        return p

    def chance_outcomes(self, a: CubeState):
        if self.current_player(a) != CHANCE:
            raise TdplayError("not a chance node")
        return self.base.chance_outcomes(a.pos)

    def apply_chance(self, a: CubeState, c) -> CubeState:
        if self.current_player(a) != CHANCE:
            raise TdplayError("not a chance node")
        return CubeState(self.base.apply_chance(a.pos, c), a.cube, a.owner, PLAY, score=a.score, crawford=a.crawford)

    def sample_chance(self, a: CubeState, rng: np.random.Generator) -> CubeState:
        if self.current_player(a) != CHANCE:
            raise TdplayError("not a chance node")
        return CubeState(self.base.sample_chance(a.pos, rng), a.cube, a.owner, PLAY, score=a.score,
                         crawford=a.crawford)

    def legal_moves(self, s: CubeState) -> list[Any]:
        if self.current_player(s) < 0:
            return []
        if s.phase == DECIDE:
            return [ROLL, DOUBLE]
        if s.phase == OFFERED:
            return [TAKE, PASS]
        return self.base.legal_moves(s.pos)

    def afterstate(self, s: CubeState, m: Any, *, check: bool = True) -> CubeState:
        if check:
            self.check_move(s, m)
        if s.phase == DECIDE:
            return CubeState(s.pos, s.cube, s.owner, OFFERED if m == DOUBLE else PLAY, score=s.score,
                             crawford=s.crawford)
        if s.phase == OFFERED:
            taker = 1 - s.pos.turn
            if m == TAKE:
                return CubeState(s.pos, 2 * s.cube, taker, PLAY, score=s.score, crawford=s.crawford)
            end = CubeState(s.pos, s.cube, s.owner, OFFERED, dropped=taker, score=s.score, crawford=s.crawford)
            return self._game_over(end, 1 - taker, s.cube)
        return self._after_play(self.base.afterstate(s.pos, m, check=False), s)

    def check_move(self, s: CubeState, m: Any) -> None:
        if self.current_player(s) < 0:
            raise IllegalMoveError("no move can be made: it is not a player's turn")
        if s.phase in (DECIDE, OFFERED):
            if m not in self.legal_moves(s):
                raise IllegalMoveError(f"{m!r} is not a decision here; legal: "
                                       + ", ".join(self.format_move(s, x) for x in self.legal_moves(s)))
            return
        if isinstance(m, CubeAction):
            raise IllegalMoveError(f"{m.name!r} is not a checker play; the dice are rolled: "
                                   f"{s.pos.dice[0]}{s.pos.dice[1]}")
        self.base.check_move(s.pos, m)

    def move_reward(self, s: CubeState, m: Any) -> float:
        return 0.0

    def outcome(self, s: CubeState) -> Outcome | None:
        if self.current_player(s) != TERMINAL:
            return None
        if self.match_length:        # the match is the game: one point to its winner
            w = 1 - s.dropped if s.dropped >= 0 else self.base.outcome(s.pos).winner
            return Outcome(returns=(1.0, -1.0) if w == 0 else (-1.0, 1.0), winner=w, reason="match")
        if s.dropped >= 0:
            w = 1 - s.dropped
            v = float(s.cube)
            return Outcome(returns=(v, -v) if w == 0 else (-v, v), winner=w, reason="dropped")
        o = self.base.outcome(s.pos)
        pts = abs(o.returns[0])
        if self.jacoby and s.cube == 1 and s.owner == CENTRED:
            pts = 1.0
        v = float(pts * s.cube)
        return Outcome(returns=(v, -v) if o.winner == 0 else (-v, v), winner=o.winner, reason=o.reason)

    def key(self, s: CubeState):
        return (s.pos.board, s.pos.turn, s.pos.dice, s.cube, s.owner, s.phase, s.dropped, s.score, s.crawford)

    # --- text ----------------------------------------------------------------------------------
    def match_info(self, s: CubeState):
        """The gnubg match ID fields of ``s`` (money play: match length 0, score 0-0)."""
        from .matchid import MatchInfo
        on_roll = 0 if s.pos.turn == OPENING else s.pos.turn
        over = self.current_player(s) == TERMINAL
        state = 4 if s.dropped >= 0 else 2 if over else 1
        turn = 1 - on_roll if s.phase == OFFERED else on_roll
        dice = s.pos.dice or (0, 0)
        return MatchInfo(cube=s.cube, cube_owner=s.owner, on_roll=on_roll, crawford=s.crawford, game_state=state,
                         turn=turn, double_offered=s.phase == OFFERED, resignation=0, dice=dice,
                         match_length=self.match_length, score=s.score)

    def to_text(self, s: CubeState) -> str:
        from .matchid import encode_match_id
        pid = self.base.position_id(s.pos)
        if s.pos.turn == OPENING:
            if s.cube != 1 or s.owner != CENTRED:
                raise TdplayError("the opening has the cube centred at 1")
            if not self.match_length:
                return pid + ":open"
            # a match's next game: the match ID holds the score (no dice, no one on roll yet)
            return f"{pid}:{encode_match_id(self.match_info(s))}:open"
        text = f"{pid}:{encode_match_id(self.match_info(s))}"
        if s.phase == PLAY and s.pos.dice is None and self.current_player(s) == CHANCE \
                and self.may_double(s, s.pos.turn):
            text += ":roll"      # the player chose to roll: the dice come next
        return text

    def from_text(self, text: str) -> CubeState:
        from .matchid import decode_match_id
        if not isinstance(text, str):
            raise InvalidPositionError("position text must be a string")
        parts = text.strip().split(":")
        if len(parts) < 2 or len(parts[1]) != 12 or parts[1].lower() == "open":
            pos = self.base.from_text(text)          # a cubeless position: the cube centred at 1
            first = CubeState(pos)
            return first if pos.turn == OPENING or pos.dice is not None or self.base.outcome(pos) is not None \
                else CubeState(pos, phase=DECIDE)
        if len(parts) > 3 or (len(parts) == 3 and parts[2] not in ("roll", "open")):
            raise InvalidPositionError(f"bad position text {text!r}: expected POSITIONID:MATCHID[:roll]")
        info = decode_match_id(parts[1])
        if info.match_length != self.match_length:
            have = f"a {info.match_length}-point match" if info.match_length else "money play"
            want = f"a {self.match_length}-point match" if self.match_length else "money play"
            raise InvalidPositionError(f"{text!r} is a position in {have}; this game is {want}")
        if info.game_state == 0:
            raise InvalidPositionError(f"{text!r}: the match ID says no game is being played")
        score, crawford = tuple(info.score), bool(info.crawford)
        if len(parts) == 3 and parts[2] == "open":
            if not self.match_length:
                raise InvalidPositionError(f"{text!r}: ':open' with a match ID is a match's next game")
            opening = CubeState(self.base.from_text(parts[0] + ":open"), score=score, crawford=crawford)
            if info.cube != 1 or info.cube_owner != CENTRED or info.double_offered or info.dice[0]:
                raise InvalidPositionError(f"{text!r}: a game's opening has the cube centred at 1 and no dice")
            return opening
        d = info.dice
        pos = self._rows_for(parts[0], info.on_roll, tuple(d) if d[0] else None)
        roll = len(parts) == 3
        ok = lambda player: may_double(info.cube, info.cube_owner, player) and not crawford  # noqa: E731
        over = self.base.current_player(pos) == TERMINAL
        if info.game_state == 3:
            raise InvalidPositionError(f"{text!r}: a resigned game; resignations are not played here")
        if over != (info.game_state == 2):
            raise InvalidPositionError(f"{text!r}: the match ID's game state does not fit the position")
        kw = dict(score=score, crawford=crawford)
        if info.game_state == 4:
            if not info.double_offered:
                raise InvalidPositionError(f"{text!r}: a dropped cube needs the double offered")
            return CubeState(pos, info.cube, info.cube_owner, OFFERED, dropped=info.turn, **kw)
        if info.double_offered:
            if info.turn != 1 - info.on_roll or d[0]:
                raise InvalidPositionError(f"{text!r}: a double is answered by the opponent before the roll")
            if not ok(info.on_roll):
                raise InvalidPositionError(f"{text!r}: the player on roll may not double this cube")
            s = CubeState(pos, info.cube, info.cube_owner, OFFERED, **kw)
        elif d[0] or roll or over or not ok(info.on_roll):
            if roll and (d[0] or not ok(info.on_roll)):
                raise InvalidPositionError(f"{text!r}: ':roll' follows a cube decision before the dice")
            s = CubeState(pos, info.cube, info.cube_owner, PLAY, **kw)
        else:
            s = CubeState(pos, info.cube, info.cube_owner, DECIDE, **kw)
        return s

    def _rows_for(self, pid: str, on_roll: int, dice: tuple[int, int] | None) -> State:
        from .game import decode_position_id
        first, second = decode_position_id(pid)
        rows = np.zeros((2, 25), np.int8)
        rows[on_roll], rows[1 - on_roll] = second, first
        return self.base.state_from_rows(rows, on_roll, dice)

    def format_move(self, s: CubeState, m: Any) -> str:
        if isinstance(m, CubeAction):
            return m.name
        return self.base.format_move(s.pos, m)

    def parse_move(self, s: CubeState, text: str) -> Any:
        if self.current_player(s) < 0:
            raise IllegalMoveError("no move can be made: it is not a player's turn")
        if s.phase in (DECIDE, OFFERED):
            word = " ".join(str(text).strip().lower().split())
            m = _WORDS[s.phase].get(word)
            if m is None:
                raise IllegalMoveError(f"{text!r} is not a decision here; legal: "
                                       + ", ".join(x.name for x in self.legal_moves(s)))
            return m
        return self.base.parse_move(s.pos, text)

    def render(self, s: CubeState, player: int | None = None, names: Sequence[str] | None = None) -> str:
        board = self.base.render(s.pos, player, names)
        who = names if names is not None else ("player 0", "player 1")
        where = "centred" if s.owner == CENTRED else f"owned by {who[s.owner]}"
        line = f"cube {s.cube}, {where}"
        if self.match_length:
            line = (f"match to {self.match_length}: {who[0]} {s.score[0]}, {who[1]} {s.score[1]}"
                    f"{' (Crawford game: no cube)' if s.crawford else ''}; " + line)
        if s.dropped >= 0:
            line += f"; {who[s.dropped]} passed"
        elif s.phase == OFFERED:
            line += f"; {who[s.pos.turn]} doubles to {2 * s.cube}: {who[1 - s.pos.turn]} takes or passes"
        elif s.phase == DECIDE:
            line += f"; {who[s.pos.turn]} may double or roll"
        return f"{board}\n{line}"

    def record_exports(self) -> dict[str, Any]:
        """.mat files: a money session per pair of agents, or one file per match (a match is one record)."""
        if self.match_length:
            from .records import MATCH_EXPORTS
            return dict(MATCH_EXPORTS)
        return super().record_exports()

    def encoder(self, name: str | None = None) -> Any:
        """The cubeless game's encoders: they read a state's board and side to move, which a
        ``CubeState`` gives as its position's (the nets are cubeless; the cube is Janowski's)."""
        return self.base.encoder(name)

    # --- agents --------------------------------------------------------------------------------
    def agents(self) -> dict[str, Any]:
        return {kind: _cubeful_factory(kind) for kind in ("td", "pubeval", "gnubg")}


# ------------------------------------------------------------------------------------------------
# agents: a cubeless agent's checker play plus a cube policy
# ------------------------------------------------------------------------------------------------
class CubefulAgent:
    """A backgammon agent of the cubeless game playing the cubeful one: checker plays are the inner
    agent's; cube decisions come from ``chances(rows, mover)`` (the player-0 cubeless heads of the
    position before the roll, the other side of ``mover`` to roll) through Janowski's formulas, or,
    without ``chances``, never double and always take."""

    def __init__(self, game: CubefulBackgammon, inner: Any, chances: Any = None, x: float | None = None,
                 searches: Sequence[Any] = (), score_aware: bool = True):
        self.game, self.inner, self.chances, self.x = game, inner, chances, x
        self.name = f"{getattr(inner, 'name', 'agent')}+cube" if chances is not None else getattr(inner, "name", "agent")
        # the fast searches behind the checker play and the chances: in a match they value positions
        # by the score's match-winning chances (score-aware play), in money play by money equity
        own = getattr(inner, "search", None)
        self.searches = [q for q in [own, *searches] if hasattr(q, "set_equity_weights")] if score_aware else []
        self._weights_for: Any = None

    @property
    def score_aware(self) -> bool:
        """Whether this agent's checker play follows the match score (a td agent on the fast search)."""
        return bool(self.game.match_length) and bool(self.searches)

    def follow_score(self, s: CubeState) -> None:
        """Give the searches the weights of ``s``'s match score and cube (``match.equity_weights``)."""
        L = self.game.match_length
        if not L or not self.searches:
            return
        key = (s.score, s.cube, s.crawford)
        if key == self._weights_for:
            return
        from .match import equity_weights
        w = equity_weights(L - s.score[0], L - s.score[1], s.cube, s.crawford)
        for q in self.searches:
            q.set_equity_weights(w)
        self._weights_for = key

    def reset(self, game: Any, player: int, rng: np.random.Generator) -> None:
        self.player = player
        self.inner.reset(self.game.base, player, rng)

    def decision(self, s: CubeState):
        """The cube decision of the player to roll in ``s`` (DECIDE or OFFERED), or None without chances:
        Janowski's money equities, or in a match ``match.match_cube_decision`` (Kazaross-XG2 chances)."""
        from .cube import CENTRED as C, OWNED, cube_decision, cube_efficiency, on_roll_heads
        if self.chances is None:
            return None
        self.follow_score(s)
        roller = s.pos.turn
        rows = rows_of(s.pos.board)
        heads0 = self.chances(np.array(rows, np.int8), 1 - roller)
        heads = on_roll_heads(heads0, roller)
        x = self.x if self.x is not None else cube_efficiency(rows, roller)
        owner = C if s.owner == CENTRED else OWNED
        L = self.game.match_length
        if L:       # match play: the match equity table's chances, not money equity
            from .match import match_cube_decision
            return match_cube_decision(heads, L - s.score[roller], L - s.score[1 - roller], cube=s.cube,
                                       owner=owner, x=x, crawford=s.crawford, post_crawford=self.game.post_crawford(s))
        return cube_decision(heads, x=x, owner=owner, cube=s.cube)

    @property
    def search(self) -> Any:
        """The inner agent's search (the terminal's hint and coach analyse checker plays with it)."""
        return getattr(self.inner, "search", None)

    def analyse(self, s: CubeState):
        """The inner agent's analysis of a checker play (``SearchAgent.analyse``) on the position."""
        analyse = getattr(self.inner, "analyse", None)
        if analyse is None:
            raise AttributeError("analyse")
        self.follow_score(s)
        return analyse(s.pos)

    def act(self, s: CubeState):
        if s.phase == DECIDE:
            d = self.decision(s)
            return DOUBLE if d is not None and d.double else ROLL
        if s.phase == OFFERED:
            d = self.decision(s)
            return TAKE if d is None or d.take else PASS
        self.follow_score(s)
        return self.inner.act(s.pos)


def _td_chances(agent: Any, ply: int) -> tuple[Any, list[Any]]:
    """(chances, the extra searches they use) of a td agent at ``ply``; the chances share the agent's
    search buffers, so they follow the same equity weights (money, or a match score's)."""
    from .search import BackgammonSearch, one_ply_heads, two_ply_targets
    search = getattr(agent, "search", None)
    if not isinstance(search, BackgammonSearch):
        raise TdplayError("cube=janowski needs a td agent on a backgammon net (198/200/211 inputs)")
    net, ws = (search.W1, search.b1, search.W2, search.b2), search.ws
    if ply >= 3:
        from engine.search import Limits
        deep = BackgammonSearch(net, Limits(depth=2))
        return _three_ply_chances(net, ws, deep), [deep]
    fn = one_ply_heads if ply <= 1 else two_ply_targets

    def chances(rows: np.ndarray, mover: int) -> np.ndarray:
        return fn(net, rows.reshape(1, 2, 25), np.array([mover], np.int64), ws)[0]
    return chances, []


def _three_ply_chances(net: Any, ws: Any, deep: Any):
    """The chances a 3-ply search sees before the roll: for each of the 21 rolls the roller's best play
    by the 2-ply search ``deep``, valued by its own 2-ply backup (the average over the opponent's 21
    replies of the heads of the best 1-ply one), averaged with the rolls' probabilities."""
    from .game import ROLLS
    from .search import two_ply_targets

    def chances(rows: np.ndarray, mover: int) -> np.ndarray:
        roller = 1 - mover
        board = np.ascontiguousarray(rows, np.int8).tobytes()
        afters, probs = [], []
        for dice, p in ROLLS:
            best = deep.search(State(board, roller, dice)).move
            afters.append(np.frombuffer(best.board, np.int8).reshape(2, 25))
            probs.append(p)
        boards = np.stack(afters)
        heads = two_ply_targets(net, boards, np.full(len(afters), roller, np.int64), ws)
        for k, b in enumerate(boards):          # a play that bears off the last checker: the exact result
            if int(b[roller].sum()) == 0:
                pts = abs(Backgammon().outcome(State(b.tobytes(), 1 - roller, None)).returns[0])
                won = [1.0, float(pts >= 2), float(pts >= 3)]
                heads[k] = won + [0.0, 0.0] if roller == 0 else [0.0, 0.0, 0.0, won[1], won[2]]
        return np.asarray(probs) @ heads
    return chances


def _gnubg_chances(agent: Any):
    from .game import gnubg_board, State as S

    def chances(rows: np.ndarray, mover: int) -> np.ndarray:
        roller = 1 - mover
        p = agent.g.probabilities(gnubg_board(S(rows.tobytes(), roller, None)), agent.ply)
        w, wg, wbg, lg, lbg = (float(v) for v in p)   # the side on roll's view
        return np.array([w, wg, wbg, lg, lbg] if roller == 0 else [1 - w, lg, lbg, wg, wbg])
    return chances


def _cubeful_factory(kind: str):
    def factory(game: CubefulBackgammon, **params: Any) -> CubefulAgent:
        from engine.params import coerce
        from engine.registry import load_agent
        params = dict(params)
        cube = str(params.pop("cube", "none" if kind == "pubeval" else "janowski")).lower()
        x = params.pop("x", None)
        score_aware = params.pop("score_aware", True)
        try:
            score_aware = bool(coerce(score_aware, bool))
        except (TypeError, ValueError):
            raise TdplayError(f"agent {kind}: score_aware={score_aware!r}: expected true or false") from None
        if cube not in ("janowski", "none"):
            raise TdplayError(f"agent {kind}: cube={cube!r}: expected janowski or none")
        if x is not None:
            try:
                x = float(coerce(x, float))
            except (TypeError, ValueError):
                raise TdplayError(f"agent {kind}: x={x!r} is not a number") from None
            if not 0.0 <= x <= 1.0:
                raise TdplayError(f"agent {kind}: x={x} must be in [0, 1]")
        spec = kind + (":" + ",".join(f"{k}={v}" for k, v in params.items()) if params else "")
        inner = load_agent(game.base, spec)
        chances, searches = None, []
        if cube == "janowski":
            if kind == "td":
                chances, searches = _td_chances(inner, int(params.get("ply", 1)))
            elif kind == "gnubg":
                chances = _gnubg_chances(inner)
            else:
                raise TdplayError(f"agent {kind}: has no cubeless chances for cube=janowski; use cube=none")
        return CubefulAgent(game, inner, chances, x, searches, score_aware)
    factory.__name__ = f"make_cubeful_{kind}_agent"
    factory.__doc__ = (f"``{kind}:...,cube=janowski|none[,x=X]`` in the cubeful game"
                       + (" (``score_aware=false``: money checker play in a match)." if kind == "td" else "."))
    return factory


def make_backgammon(cube: str = "none", jacoby: bool = True, match: int = 0) -> Backgammon | CubefulBackgammon:
    """The ``backgammon`` game: cubeless (``cube=none``, the default), money play with the doubling
    cube (``cube=money``; ``jacoby=false`` without the Jacoby rule), or an N-point match with the cube
    and the Crawford rule (``match=N``, 1 to 25; the match is the game, worth 1 to its winner)."""
    c = str(cube).lower()
    if match:
        if c not in ("none", "money", "match"):
            raise TdplayError(f"backgammon: cube={cube!r}: a match is played with the cube")
        return CubefulBackgammon(match_length=match)
    if c == "none":
        if not jacoby:
            raise TdplayError("jacoby=false applies to the cube: give cube=money")
        return Backgammon()
    if c == "money":
        return CubefulBackgammon(jacoby=jacoby)
    raise TdplayError(f"backgammon: cube={cube!r}: expected none or money (or match=N for a match)")
