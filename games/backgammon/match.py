"""Match-play mathematics for n-point backgammon matches: the match equity table, the Crawford rule
and match-equity cube decisions from cubeless chances.

**The table.** ``KAZAROSS_XG2`` is Neil Kazaross's "Kazaross XG2 25 point MET" (2011), as
transcribed for GNU Backgammon by Michael Petch (gnubg's met/Kazaross-XG2.xml; XG rollouts to 9
points, GNUbg Supremo rollouts to 15, extended to 25 by projecting take points). Its numbers are in
data/kazaross_xg2_met.csv with the file's notice (a permissive licence, not gnubg's GPL). It holds
MWC(a, b), the match-winning chance of the player a-away against an opponent b-away before a game,
a, b = 1..25, pre-Crawford (an entry at 1-away is the Crawford game, the first game after a side
reaches 1-away), and the post-Crawford MWC of the trailer n-away against the leader 1-away. A table
can also be built from any function (``MatchEquityTable.from_function``, e.g. gnubg_nn's own table
in the tests).

**Crawford rule.** The first game after a side reaches 1-away is the Crawford game: no cube in it.
Every later game is post-Crawford: the cube is back, the leader (1-away) never doubles (a won
single game already wins the match), the trailer doubles at once (see below: the model finds it).

**Cube decisions** (``match_cube_decision``) of the player on roll from its five cubeless heads
(win, wg, wbg, lg, lbg; gammons include backgammons) before the dice, the cube at value ``cube``
centred or owned by the player on roll. All equities are in MWC of the player on roll.

* Outcome values at cube value v, the gammon mix of the heads held fixed (as Janowski holds W, L):
  WIN(v) = the MWC after winning, averaged over single / gammon / backgammon (v, 2v, 3v points) with
  the conditional fractions (win - wg, wg - wbg, wbg) / win, each score valued through the table
  with the Crawford transitions of ``match_score_after``; LOSE(v) likewise. The *dead cube*
  (cubeless) MWC is p WIN(v) + (1 - p) LOSE(v), p = P(win).
* **Dead cube, exact**: ND = dead MWC at the cube where it is; DT = dead MWC at 2 x cube (after a
  take the opponent owns it); DP = MWC after winning ``cube`` points (a single game). The dead take
  point of the opponent is where DT = DP: p* = (DP - LOSE(2c)) / (WIN(2c) - LOSE(2c)) in the
  doubler's p, the opponent's take point 1 - p*.
* **Live cube** (x = 1): Janowski's live-cube lines carried over to match-winning chances (this
  module's own extension; the same idea as gnubg's 0-ply cubeful match evaluation, live take
  points computed recursively from the table, but not its code): the fully live MWC is piecewise
  linear in p. With the cube at v, its
  lower end is the opponent's cash (p at my live take point, MWC after losing v points) where the
  opponent may double, else (0, LOSE(v)); its upper end is my cash (my live cash point, MWC after
  winning v) where I may double, else (1, WIN(v)); beyond a cash point the side that could cash
  plays on for its gammons where that is better for it (the line from the cash on to (1, WIN(v)),
  or (0, LOSE(v)), as cube.py's live lines). Take points come from the same lines one cube level
  up (the taker owning the cube at 2v), recursively until the cube is dead, so they follow the
  table, the gammon rates and the cube level.
* **Cube efficiency x**: the equity used is x * live + (1 - x) * dead (Janowski's definition of
  x; x = 0 is the dead cube, exactly the dead-cube decisions above, with no later cube action).
  Default x = 0.68, the value games/backgammon/cube.py uses for contact; callers pass
  cube.cube_efficiency(board). For the centred cube this is the plain interpolation, not
  Janowski's 4/(4 - x) centred formula (they differ by <= about 0.02 of a money point).
* **Free doubles**: where a side may double and its losses at v already lose the match (v >= the
  other side's points needed: the post-Crawford trailer, the 4-away owner of a 2-cube against
  2-away), doubling costs it nothing, so (for x > 0) it doubles at once when that is better for it
  than playing on, and the other side takes or passes, whichever is better. The player on roll's
  own free double is its decision now, so it is applied only after a take.
* **The decision** is then as in cube.py: the opponent takes iff DT <= DP; double iff
  min(DT, DP) >= ND; "too good to double" when the opponent would pass and ND > DP.
* **Caps**: no cube in the Crawford game; a side may double only while v < its points needed
  (doubling past the match gains nothing: the cube is dead for the owner), so the post-Crawford
  leader never doubles; the redouble after a take is capped the same way. Post-Crawford the
  trailer's double costs nothing (losing 2v loses the match as losing v does), so DT >= ND and the
  model doubles at once; the leader's free drop follows from the table (at 2-away it passes when
  the trailer is the favourite: DMP 50% against the game).

Approximations: the live model holds the gammon fractions fixed as p moves, treats the cube as
turned exactly at the take point (no market losers), is linear between cash points and lets free
doubles happen at once (at the current p, not a roll later); gnubg's 0-ply cubeful evaluation is
similar in spirit but not the same. Against gnubg_nn.evaluate_cube_decision at eight scores
(tests/test_backgammon_match.py) every decision whose gnubg margins exceed 0.01 MWC agrees (2,315
of 2,315), 99.3% above 0.005, 96.1% of all. Tables past 25-away are refused.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable, Sequence

from games.backgammon.cube import CONTACT_X, action_words

__all__ = ["MatchEquityTable", "KAZAROSS_XG2", "MatchScore", "mwc", "match_score_after", "equity_weights",
           "emg_to_mwc", "mwc_to_emg",
           "MatchCubeDecision", "match_cube_decision", "dead_take_point", "format_match_decision",
           "CENTRED", "OWNED", "OPPONENT"]

CENTRED, OWNED, OPPONENT = "centred", "owned", "opponent"    # cube owner, seen by the player on roll
MET_FILE = Path(__file__).with_name("data") / "kazaross_xg2_met.csv"


class MatchEquityTable:
    """MWC(a, b) before a game, pre-Crawford (the Crawford game where a side is 1-away), and the
    post-Crawford MWC of the trailer; a, b = 1..length."""

    def __init__(self, pre: Sequence[Sequence[float]], post: Sequence[float], name: str = ""):
        n = len(pre)
        if n < 1 or any(len(r) != n for r in pre) or len(post) != n:
            raise ValueError("a match equity table needs an n x n pre-Crawford table and n post-Crawford values")
        self.pre = tuple(tuple(float(v) for v in r) for r in pre)
        self.post = tuple(float(v) for v in post)
        self.length = n
        self.name = name

    @classmethod
    def from_csv(cls, path: Path | str, name: str = "") -> "MatchEquityTable":
        """The layout of data/kazaross_xg2_met.csv: '#' comments, rows 'pre,a,...' and one 'post,1,...'."""
        pre: dict[int, list[float]] = {}
        post: list[float] = []
        for line in Path(path).read_text().splitlines():
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            kind, a, *vals = line.split(",")
            if kind == "pre":
                pre[int(a)] = [float(v) for v in vals]
            elif kind == "post":
                post = [float(v) for v in vals]
            else:
                raise ValueError(f"{path}: unknown row kind {kind!r}")
        if sorted(pre) != list(range(1, len(pre) + 1)):
            raise ValueError(f"{path}: pre-Crawford rows must be 1..n")
        return cls([pre[a] for a in sorted(pre)], post, name)

    @classmethod
    def from_function(cls, f: Callable[[int, int], float], length: int,
                      post: Sequence[float] | None = None, name: str = "") -> "MatchEquityTable":
        """A table from f(a, b) = pre-Crawford MWC; the post-Crawford values default to KAZAROSS_XG2's."""
        pre = [[f(a, b) for b in range(1, length + 1)] for a in range(1, length + 1)]
        if post is None:
            post = KAZAROSS_XG2.post[:length]
        return cls(pre, post, name)

    def mwc(self, away_me: int, away_opp: int, crawford: bool = False, post_crawford: bool = False) -> float:
        """MWC of the player away_me-away against away_opp-away before a game. 0 (or less) away =
        the match is over: 1.0 for me, 0.0 for the opponent. A score with a side 1-away is the
        Crawford game unless ``post_crawford`` (both flags only say which; ``crawford`` with no side
        1-away is refused)."""
        a, b = int(away_me), int(away_opp)
        if a <= 0 and b <= 0:
            raise ValueError(f"both sides cannot have won: {a}-away, {b}-away")
        if a <= 0:
            return 1.0
        if b <= 0:
            return 0.0
        if crawford and post_crawford:
            raise ValueError("a game cannot be both the Crawford game and post-Crawford")
        if (crawford or post_crawford) and 1 not in (a, b):
            raise ValueError(f"Crawford / post-Crawford needs a side 1-away, not {a}-away, {b}-away")
        if a > self.length or b > self.length:
            raise ValueError(f"the table {self.name or ''} covers 1..{self.length} away, not {a}, {b}")
        if post_crawford:
            if a == 1:
                return 1.0 - self.post[b - 1]
            return self.post[a - 1]
        return self.pre[a - 1][b - 1]


KAZAROSS_XG2 = MatchEquityTable.from_csv(MET_FILE, "Kazaross-XG2")


def mwc(away_me: int, away_opp: int, crawford: bool = False, post_crawford: bool = False,
        met: MatchEquityTable = KAZAROSS_XG2) -> float:
    """Match-winning chance of the player away_me-away against away_opp-away (Kazaross-XG2 by default)."""
    return met.mwc(away_me, away_opp, crawford, post_crawford)


@dataclass(frozen=True)
class MatchScore:
    """The score before a game, as points still needed; at most one of crawford / post_crawford."""
    away_me: int
    away_opp: int
    crawford: bool = False
    post_crawford: bool = False

    @property
    def over(self) -> bool:
        return self.away_me <= 0 or self.away_opp <= 0

    @property
    def cube_allowed(self) -> bool:
        """No cube in the Crawford game (nor after the match)."""
        return not self.over and not self.crawford

    def mwc(self, met: MatchEquityTable = KAZAROSS_XG2) -> float:
        return met.mwc(self.away_me, self.away_opp, self.crawford, self.post_crawford)

    def swapped(self) -> "MatchScore":
        return MatchScore(self.away_opp, self.away_me, self.crawford, self.post_crawford)


def match_score_after(away_me: int, away_opp: int, points_won_by_me: int, crawford_game: bool = False) -> MatchScore:
    """The score of the next game after one worth ``points_won_by_me`` (negative: won by the
    opponent). The next game is the Crawford game when a side reaches 1-away and neither was
    1-away before; it is post-Crawford when a side was already 1-away (the game just played was
    then the Crawford game, ``crawford_game``, or post-Crawford itself)."""
    a, b, pts = int(away_me), int(away_opp), int(points_won_by_me)
    if a <= 0 or b <= 0:
        raise ValueError(f"the match is already over at {a}-away, {b}-away")
    if pts == 0:
        raise ValueError("a game is won by one side: points_won_by_me must not be 0")
    if crawford_game and 1 not in (a, b):
        raise ValueError(f"the Crawford game needs a side 1-away, not {a}-away, {b}-away")
    na, nb = (a - pts, b) if pts > 0 else (a, b + pts)
    if na <= 0 or nb <= 0:
        return MatchScore(na, nb)
    was_one = 1 in (a, b)
    is_one = 1 in (na, nb)
    return MatchScore(na, nb, crawford=is_one and not was_one, post_crawford=is_one and was_one)


def _outcome_mwcs(away0: int, away1: int, cube: int, crawford: bool,
                  met: MatchEquityTable) -> tuple[list[float], list[float]]:
    """Player 0's MWC after winning and after losing 1, 2, 3 times ``cube`` points."""
    win = [match_score_after(away0, away1, k * cube, crawford).mwc(met) for k in (1, 2, 3)]
    lose = [match_score_after(away0, away1, -k * cube, crawford).mwc(met) for k in (1, 2, 3)]
    return win, lose


def equity_weights(away0: int, away1: int, cube: int = 1, crawford: bool = False,
                   met: MatchEquityTable = KAZAROSS_XG2) -> tuple[float, ...]:
    """Score-aware checker play: weights (c, a1..a5) with which c + a . heads (player 0's cubeless
    heads win, wg, wbg, lg, lbg) is player 0's match-winning chance after this game, the cube dead
    at ``cube``, in gnubg's *normalised* units (EMG, equivalent to money game: -1 = losing a single
    game, +1 = winning one, so a gammon is worth what the score makes it, 0 at DMP or in a Crawford
    game where a gammon gains nothing). ``emg_to_mwc`` turns such a value back into MWC."""
    win, lose = _outcome_mwcs(away0, away1, int(cube), crawford, met)
    span = win[0] - lose[0]
    if span <= 0.0:
        raise ValueError(f"winning and losing a game are worth the same at {away0}-away, {away1}-away")
    s = 2.0 / span
    return (-1.0, s * span, s * (win[1] - win[0]), s * (win[2] - win[1]), s * (lose[1] - lose[0]),
            s * (lose[2] - lose[1]))


def emg_to_mwc(emg: float, away0: int, away1: int, cube: int = 1, crawford: bool = False,
               met: MatchEquityTable = KAZAROSS_XG2) -> float:
    """Player 0's MWC of a normalised value (``equity_weights``' units) at that score and cube."""
    win, lose = _outcome_mwcs(away0, away1, int(cube), crawford, met)
    return lose[0] + (float(emg) + 1.0) * (win[0] - lose[0]) / 2.0


def mwc_to_emg(mwc: float, away0: int, away1: int, cube: int = 1, crawford: bool = False,
               met: MatchEquityTable = KAZAROSS_XG2) -> float:
    """Player 0's MWC in normalised units (``equity_weights``' units): -1 losing, +1 winning a single game."""
    win, lose = _outcome_mwcs(away0, away1, int(cube), crawford, met)
    return 2.0 * (float(mwc) - lose[0]) / (win[0] - lose[0]) - 1.0


# --------------------------------------------------------------------------------------------
# cube decisions
# --------------------------------------------------------------------------------------------
def _fractions(heads: Sequence[float]) -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
    """p and the conditional (single, gammon, backgammon) fractions of wins and of losses."""
    w, wg, wbg, lg, lbg = (min(1.0, max(0.0, float(v))) for v in heads)
    lose = 1.0 - w
    wg, lg = min(wg, w), min(lg, lose)
    wbg, lbg = min(wbg, wg), min(lbg, lg)
    fw = ((w - wg) / w, (wg - wbg) / w, wbg / w) if w > 0 else (1.0, 0.0, 0.0)
    fl = ((lose - lg) / lose, (lg - lbg) / lose, lbg / lose) if lose > 0 else (1.0, 0.0, 0.0)
    return w, fw, fl


class _Model:
    """Dead and live MWC lines of one position's gammon mix at one score (player on roll = 'me')."""

    def __init__(self, score: MatchScore, fw, fl, met: MatchEquityTable):
        self.s, self.fw, self.fl, self.met = score, fw, fl, met
        self.win_value = lru_cache(None)(self._win_value)
        self.lose_value = lru_cache(None)(self._lose_value)
        self.take_me = lru_cache(None)(self._take_me)
        self.take_opp = lru_cache(None)(self._take_opp)

    def after(self, points: int) -> float:
        return match_score_after(self.s.away_me, self.s.away_opp, points, self.s.crawford).mwc(self.met)

    def _win_value(self, v: int) -> float:
        return sum(f * self.after(k * v) for k, f in zip((1, 2, 3), self.fw) if f > 0)

    def _lose_value(self, v: int) -> float:
        return sum(f * self.after(-k * v) for k, f in zip((1, 2, 3), self.fl) if f > 0)

    def dead(self, p: float, v: int) -> float:
        return p * self.win_value(v) + (1.0 - p) * self.lose_value(v)

    def can_double(self, me: bool, v: int, owner: str) -> bool:
        """The side may turn a cube at v: it is centred or its own, no Crawford game, v < its points needed."""
        if self.s.crawford:
            return False
        mine = owner in (CENTRED, OWNED) if me else owner in (CENTRED, OPPONENT)
        return mine and v < (self.s.away_me if me else self.s.away_opp)

    def ends(self, v: int, owner: str) -> tuple[tuple[float, float], tuple[float, float]]:
        """(p, MWC) of the ends of my fully live line with the cube at v, ``owner`` seen by me."""
        lo = (self.take_me(v), self.after(-v)) if self.can_double(False, v, owner) else (0.0, self.lose_value(v))
        hi = (1.0 - self.take_opp(v), self.after(v)) if self.can_double(True, v, owner) else (1.0, self.win_value(v))
        return lo, hi

    def live(self, p: float, v: int, owner: str) -> float:
        """My fully live MWC: linear between the two ends; beyond a cash point the side that can
        cash plays on for its gammons, the line from the cash to (1, WIN(v)) (or (0, LOSE(v)))
        where that is better for it, as Janowski's live lines do in cube.py."""
        (p0, e0), (p1, e1) = self.ends(v, owner)
        if p >= p1:
            if p1 >= 1.0:
                return e1
            return max(e1, e1 + (self.win_value(v) - e1) * (p - p1) / (1.0 - p1))
        if p <= p0:
            if p0 <= 0.0:
                return e0
            return min(e0, self.lose_value(v) + (e0 - self.lose_value(v)) * p / p0)
        return e0 + (e1 - e0) * (p - p0) / (p1 - p0)

    def free_double(self, me: bool, v: int, owner: str) -> bool:
        """A side may double at v and it costs it nothing: its losses at v already lose the match
        (v >= the other side's points needed), so it doubles at once (the post-Crawford trailer,
        the 4-away owner of a 2-cube against 2-away)."""
        return self.can_double(me, v, owner) and v >= (self.s.away_opp if me else self.s.away_me)

    def equity(self, p: float, v: int, owner: str, x: float, top: bool = True) -> float:
        """x * live + (1 - x) * dead, except where a side has a free double: that side doubles at
        once when that is better for it than playing on (the other side then takes or passes,
        whichever is better for it); for the player on roll only below the top level, as its own
        decision now is what is being valued. x = 0 is the dead cube: no later cube action at all."""
        plain = self.dead(p, v) if x == 0.0 else x * self.live(p, v, owner) + (1.0 - x) * self.dead(p, v)
        if x == 0.0:
            return plain
        if self.free_double(False, v, owner):
            return min(plain, max(self.after(-v), self.equity(p, 2 * v, OWNED, x, top=False)))
        if not top and self.free_double(True, v, owner):
            return max(plain, min(self.after(v), self.equity(p, 2 * v, OPPONENT, x, top=False)))
        return plain

    @staticmethod
    def _solve(line: Callable[[float], float], target: float, increasing: bool) -> float:
        """The p in [0, 1] where a monotone piecewise-linear ``line`` meets ``target`` (bisection)."""
        lo, hi = 0.0, 1.0
        if increasing:
            if line(0.0) >= target:
                return 0.0
            if line(1.0) < target:
                return 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if line(mid) < target:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def _take_me(self, v: int) -> float:
        """My fully live take point (my p) when the opponent doubles v -> 2v: I then own the cube."""
        return self._solve(lambda p: self.live(p, 2 * v, OWNED), self.after(-v), True)

    def _take_opp(self, v: int) -> float:
        """The opponent's fully live take point (its p = 1 - mine) when I double v -> 2v."""
        cash = self.after(v)                   # my MWC if it passes
        # it takes while my MWC with its owned 2v cube is <= cash: solve in my p, then turn round
        p_me = self._solve(lambda p: self.live(p, 2 * v, OPPONENT), cash, True)
        return 1.0 - p_me


@dataclass(frozen=True)
class MatchCubeDecision:
    """A match cube decision of the player on roll; ND, DT, DP in its match-winning chances."""
    nd: float
    dt: float
    dp: float
    equity: float        # MWC of the proper action: max(ND, min(DT, DP)) (ND where no double is possible)
    action: str          # "no double" | "double, take" | "double, pass" | "too good to double" ("redouble" if owned)
    double: bool
    take: bool
    can_double: bool     # False in the Crawford game or with the cube dead for the player on roll
    p: float
    x: float
    owner: str
    cube: int
    score: MatchScore
    take_point: float    # the opponent's take point (its own winning chance), x-interpolated
    dead_take_point: float

    @property
    def response(self) -> str:
        return "take" if self.take else "pass"


def match_cube_decision(heads: Sequence[float], away_me: int, away_opp: int, cube: int = 1,
                        owner: str = CENTRED, x: float = CONTACT_X, crawford: bool = False,
                        post_crawford: bool = False, met: MatchEquityTable = KAZAROSS_XG2) -> MatchCubeDecision:
    """The cube decision of the player on roll (``away_me``-away) from its cubeless heads (win, wg,
    wbg, lg, lbg) before the dice, the cube at ``cube`` centred or its own; x = 0 gives the exact
    dead-cube decisions, x > 0 interpolates towards the fully live cube (module docstring)."""
    if not 0.0 <= x <= 1.0:
        raise ValueError(f"cube efficiency x must be in [0, 1], not {x}")
    if owner not in (CENTRED, OWNED):
        raise ValueError(f"the player on roll can double only a centred cube or its own, not {owner!r}")
    cube = int(cube)
    if cube < 1 or cube & (cube - 1):
        raise ValueError(f"the cube value must be a power of two, not {cube}")
    score = MatchScore(int(away_me), int(away_opp), bool(crawford), bool(post_crawford))
    if score.over:
        raise ValueError(f"the match is over at {away_me}-away, {away_opp}-away")
    score.mwc(met)                               # validates the flags and the table's range
    if crawford and cube != 1:
        raise ValueError("there is no cube in the Crawford game: its value is 1")
    p, fw, fl = _fractions(heads)
    m = _Model(score, fw, fl, met)
    nd = m.equity(p, cube, owner, x)
    dt = m.equity(p, 2 * cube, OPPONENT, x)
    dp = m.after(cube)
    # the opponent's take point (its p) with efficiency x and the dead one
    tp = 1.0 - m._solve(lambda q: m.equity(q, 2 * cube, OPPONENT, x), dp, True)
    dtp = dead_take_point(heads, away_me, away_opp, cube, crawford, post_crawford, met)
    can = m.can_double(True, cube, owner)
    word = "double" if owner == CENTRED else "redouble"
    take = dt <= dp
    if not can:
        why = "Crawford game" if crawford else "dead cube"
        return MatchCubeDecision(nd, dt, dp, nd, f"no {word} ({why})", False, take, False, p, float(x), owner,
                                 cube, score, tp, dtp)
    best = min(dt, dp)
    double = best >= nd
    action = action_words(owner == CENTRED, double, take, nd, dp)
    return MatchCubeDecision(nd, dt, dp, max(nd, best), action, double, take, True, p, float(x), owner, cube,
                             score, tp, dtp)


def dead_take_point(heads: Sequence[float], away_me: int, away_opp: int, cube: int = 1,
                    crawford: bool = False, post_crawford: bool = False,
                    met: MatchEquityTable = KAZAROSS_XG2) -> float:
    """The opponent's dead-cube take point (its own winning chance) when the player on roll doubles
    ``cube`` -> 2 cube: where the dead MWC at 2 cube equals the MWC after winning ``cube``, i.e.
    1 - (DP - LOSE(2c)) / (WIN(2c) - LOSE(2c)), clamped to [0, 1]: the taker's risk / (risk + gain)
    read off the table, the gammon mix of the heads included. Without gammons, the 4-away trailer
    doubling the 2-away leader: risk = MWC(2,3) - MWC(2,2), gain = 1 - MWC(2,3), take point 19.9%."""
    score = MatchScore(int(away_me), int(away_opp), bool(crawford), bool(post_crawford))
    _, fw, fl = _fractions(heads)
    m = _Model(score, fw, fl, met)
    win, lose, dp = m.win_value(2 * cube), m.lose_value(2 * cube), m.after(cube)
    if win <= lose:
        return 0.0
    return 1.0 - min(1.0, max(0.0, (dp - lose) / (win - lose)))


def format_match_decision(d: MatchCubeDecision) -> str:
    """``cube (3-away 5-away, centred, x=0.68): double, take, ND 62.1%  DT 64.0%  DP 71.1%  (take point 24.3%)``."""
    s = d.score
    tag = " Crawford" if s.crawford else " post-Crawford" if s.post_crawford else ""
    where = "centred" if d.owner == CENTRED else "yours"
    cube = "" if d.cube == 1 else f" at {d.cube}"
    return (f"cube ({s.away_me}-away {s.away_opp}-away{tag}, {where}{cube}, x={d.x:.2f}): {d.action}, "
            f"ND {100 * d.nd:.1f}%  DT {100 * d.dt:.1f}%  DP {100 * d.dp:.1f}%  (take point {100 * d.take_point:.1f}%)")
