"""Reading Jellyfish / GNU Backgammon ``.mat`` match files (``export match mat`` / ``import mat``).

``parse_mat(text)`` reads the text into a ``MatFile`` of ``MatGame``s, each a list of ``MatAction``s in
the order they were played; ``replay_mat(mat, game_number)`` plays one game again and checks every
roll, checker play, cube action and the result against them: a money session (``0 point match``)
on this project's money-game rules (``backgammon:cube=money``), an ``L point match`` on the match
rules (``backgammon:match=L``, from the game's score, the Crawford rule included). Every problem is
one ``TdplayError`` line naming the game and the file's line.

The format (not formally specified; the layout below is GNU Backgammon's writer, ``ExportMatchMat`` /
``ExportGameJF`` in gnubg's ``export.c``, and this project's ``records.export_mat``):

* optional attribute / comment lines starting with ``;`` (``; [Site "..."]``), skipped anywhere;
* `` N point match`` (``0`` = a money session);
* per game: `` Game K`` (K = 1, 2, ...), a players line ``name0 : score0      name1 : score1``, then
  numbered rows ``  n) CELL      CELL``: the left column is one player, the right the other. A
  cell is a roll and its play in single-die steps (``31: 8/5 6/5``, ``25/22`` from the bar, ``6/0``
  off, ``*`` for a hit; ``63:`` with nothing after is a roll without a legal play), ``Doubles => V``,
  ``Takes`` or ``Drops``. ``Wins N point(s)`` (optionally ``and the match``) stands in the winner's
  column, on its own unnumbered line or, after a ``Drops`` in the left column, on the same row.
  A game the right column opens starts ``  1)`` with an empty left cell. Which column a lone cell
  belongs to is read from its indentation (right: 20 or more characters after the row number).

Results: a ``Wins`` line where the replay ends the game must give the points the game scores (the
cube times 1, 2 or 3; a match counts them uncapped, as GNU Backgammon writes them: ``Wins 6 points``
when 2 were needed); one ``and the match`` may give fewer. A ``Wins N points`` line while the game
is not over is the loser's **resignation**: accepted when N is the cube times 1, 2 or 3 (a single,
gammon or backgammon resigned), reported as ``MatReplay.resigned`` with the outcome's reason
``"resigned"``; the game's last state is the unfinished position. In a match each game's score line
must follow the previous game's score and points, and no game may follow the one that won it.

The **Crawford game** is not written in a ``.mat``: it is inferred (``crawford_game``) as the game in
which a side's score is L-1 for the first time in the file; the cube is refused there. Later games
are post-Crawford (the cube is back).

Not supported (refused with a clear line): beavers and raccoons (``Beavers => 4``: this game plays
no beavers), Snowie's ``Illegal play`` cells and edited positions, matches longer than 25 points,
variants other than backgammon (``; [Variation ...]`` is skipped as a comment line, not honoured).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from typing import Any

from engine.game import TERMINAL, Outcome, TdplayError

RIGHT_COLUMN = 20        # a lone cell starting this many characters after "n)" is the right column's


@dataclass
class MatAction:
    player: int                         # 0 = left column, 1 = right column
    kind: str                           # "move" | "double" | "take" | "drop"
    dice: tuple[int, int] | None        # the roll of a "move", as written
    text: str                           # the cell as written ("31: 8/5 6/5", "Doubles => 2", "Takes")
    line: int                           # 1-based line number in the file
    value: int = 0                      # the cube value a "double" offers


@dataclass
class MatGame:
    number: int
    players: tuple[str, str]
    scores: tuple[int, int]
    actions: list[MatAction]
    winner: int | None                  # column of the "Wins" line, None for an unfinished game
    points: int                         # points of the "Wins" line (0 without one)
    line: int = 0                       # line of " Game K"
    result_line: int = 0                # line of the "Wins" cell
    and_match: bool = False             # "Wins N points and the match"
    players_line: int = 0               # line of the players line (the score before the game)


@dataclass
class MatFile:
    match_length: int
    games: list[MatGame] = field(default_factory=list)


def _err(where: str, msg: str) -> TdplayError:
    return TdplayError(f"{where}: {msg}")


def _q(s: str) -> str:
    return "'" + " ".join(s.split()) + "'"


_HEADER = re.compile(r"^\s*(\d+)\s+point\s+match\s*$", re.I)
_GAME = re.compile(r"^\s*game\s+(\S+)\s*$", re.I)
_PLAYERS = re.compile(r"^\s*(?P<a>\S.*?)\s*:\s*(?P<sa>\d+)\s*(?P<b>\S.*?)\s*:\s*(?P<sb>\d+)\s*$")
_ROW = re.compile(r"^(\s*)(\d+)\)(.*)$")
_CELL_START = re.compile(r"(?<!\S)(?:\S+:(?=\s|$)|doubles\b|beavers\b|raccoons\b|takes?\b|drops?\b|wins?\b)", re.I)
_ROLL = re.compile(r"^(\S+):\s*(.*)$")
_STEP = re.compile(r"^(?:\d{1,2}|bar|off)\*?(?:/(?:\d{1,2}|bar|off)\*?)+(?:\(\d\))?$", re.I)
_DOUBLE = re.compile(r"^doubles\s*=>\s*(\d+)$", re.I)
_WINS = re.compile(r"^wins\s+(\d+)\s+points?(\s+and\s+the\s+match)?$", re.I)


def _cells(rest: str, offset: int, where: str) -> list[tuple[int, str]]:
    """(column offset, cell text) of a row's cells, ``rest`` being the text after ``n)``."""
    starts = [m.start() for m in _CELL_START.finditer(rest)]
    lead = rest[:starts[0]] if starts else rest
    if lead.strip():
        raise _err(where, f"{_q(lead)} is not a cell (expected a roll 'DD: play', 'Doubles => N', "
                          "'Takes', 'Drops' or 'Wins N points')")
    return [(s, rest[s:e].strip()) for s, e in zip(starts, starts[1:] + [len(rest)])]


def _read_cell(text: str, where: str) -> tuple[str, Any]:
    """The kind of a cell and its value: ("move", dice), ("double", V), ("take", None),
    ("drop", None) or ("wins", (points, and_match))."""
    low = text.lower()
    if low.startswith(("beavers", "raccoons")):
        raise _err(where, f"{_q(text)}: beavers are not played here (the game has no beavers)")
    if low.startswith("doubles"):
        m = _DOUBLE.match(text)
        if not m:
            raise _err(where, f"{_q(text)} is not 'Doubles => N'")
        return "double", int(m.group(1))
    if low.startswith("take"):
        if low not in ("take", "takes"):
            raise _err(where, f"{_q(text)}: 'Takes' stands alone in its cell")
        return "take", None
    if low.startswith("drop"):
        if low not in ("drop", "drops"):
            raise _err(where, f"{_q(text)}: 'Drops' stands alone in its cell")
        return "drop", None
    if low.startswith("win"):
        m = _WINS.match(text)
        if not m or int(m.group(1)) < 1:
            raise _err(where, f"{_q(text)} is not 'Wins N point(s)'")
        return "wins", (int(m.group(1)), bool(m.group(2)))
    m = _ROLL.match(text)
    if not m or not re.fullmatch(r"[1-6][1-6]", m.group(1)):
        raise _err(where, f"{_q(text)} is not a roll")
    for tok in m.group(2).split():
        if not _STEP.match(tok) or any(int(p) > 25 for p in re.findall(r"\d+", tok.split("(")[0])):
            raise _err(where, f"{tok!r} in {_q(text)} is not a checker step (such as 13/7, 25/22 or 6/0)")
    return "move", (int(m.group(1)[0]), int(m.group(1)[1]))


def parse_mat(text: str) -> MatFile:
    """The games of a ``.mat`` text; a ``TdplayError`` naming the line of the first problem."""
    lines = str(text).splitlines()
    k = 0

    def skip() -> None:
        nonlocal k
        while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith(";")):
            k += 1

    skip()
    if k >= len(lines):
        raise TdplayError("line 1: no ' N point match' header: the file has no match")
    m = _HEADER.match(lines[k])
    if not m:
        raise _err(f"line {k + 1}", f"{_q(lines[k])} is not the ' N point match' header")
    mat = MatFile(int(m.group(1)))
    k += 1
    while True:
        skip()
        if k >= len(lines):
            break
        mat.games.append(_parse_game(lines, k, len(mat.games) + 1, mat))
        k = mat.games[-1]._end                      # type: ignore[attr-defined]
    if not mat.games:
        raise _err(f"line {len(lines)}", "the match has no ' Game 1'")
    return mat


def _parse_game(lines: list[str], k: int, number: int, mat: MatFile) -> MatGame:
    g = _GAME.match(lines[k])
    if not g:
        raise _err(f"line {k + 1}", f"expected ' Game {number}', got {_q(lines[k])}")
    if g.group(1) != str(number):
        raise _err(f"line {k + 1}", f"{_q(lines[k])} is out of order: expected ' Game {number}'")
    gline = k + 1
    k += 1
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith(";")):
        k += 1
    where = f"game {number}, line {k + 1}"
    if k >= len(lines):
        raise _err(f"game {number}, line {gline}", "the game has no players line 'name : score   name : score'")
    p = _PLAYERS.match(lines[k])
    if not p:
        raise _err(where, f"{_q(lines[k])} is not the players line 'name : score   name : score'")
    players = (p.group("a"), p.group("b"))
    scores = (int(p.group("sa")), int(p.group("sb")))
    if mat.games:
        prev = mat.games[0]
        if players != prev.players:
            raise _err(where, f"players {players[0]!r} and {players[1]!r} are not game 1's "
                              f"({prev.players[0]!r} and {prev.players[1]!r})")
        last = mat.games[-1]
        if last.winner is None:
            raise _err(where, f"game {last.number} has no result, yet game {number} follows it")
        want = list(last.scores)
        want[last.winner] += last.points
        if list(scores) != want:
            raise _err(where, f"scores {scores[0]}-{scores[1]} do not follow game {last.number} "
                              f"({last.scores[0]}-{last.scores[1]}, then {last.points} to "
                              f"{last.players[last.winner]!r}): expected {want[0]}-{want[1]}")
    game = MatGame(number, players, scores, [], None, 0, line=gline, players_line=k + 1)
    k += 1
    expect_row = 1
    cube, pending, dropped = 1, None, None   # pending: the column whose double awaits an answer
    while k < len(lines):
        raw = lines[k]
        where = f"game {number}, line {k + 1}"
        if not raw.strip() or raw.lstrip().startswith(";"):
            k += 1
            continue
        if _GAME.match(raw):
            break
        r = _ROW.match(raw)
        if r:
            if int(r.group(2)) != expect_row:
                raise _err(where, f"row {r.group(2)}) is out of order: expected {expect_row})")
            expect_row += 1
            cells = _cells(r.group(3), 0, where)
            if not cells:
                raise _err(where, f"row {r.group(2)}) is empty")
            if len(cells) > 2:
                raise _err(where, f"row {r.group(2)}) has {len(cells)} cells; a row has at most two")
            if len(cells) == 2 and cells[0][0] >= RIGHT_COLUMN:
                raise _err(where, f"{_q(cells[0][1])} stands in the right column, yet {_q(cells[1][1])} follows it")
            placed = [(0 if len(cells) == 2 and i == 0 else 1 if len(cells) == 2 else
                       int(off >= RIGHT_COLUMN), t) for i, (off, t) in enumerate(cells)]
        else:
            t = raw.strip()
            if not t.lower().startswith("win"):
                raise _err(where, f"{_q(raw)} is neither a numbered row 'n) ...' nor a 'Wins' line")
            placed = [(int(len(raw) - len(raw.lstrip()) >= RIGHT_COLUMN), t)]
        for col, cell in placed:
            if game.winner is not None:
                raise _err(where, f"{_q(cell)} follows the game's result "
                                  f"(line {game.result_line})")
            kind, val = _read_cell(cell, where)
            acts = game.actions
            if kind == "wins":
                pts, and_match = val
                if not acts:
                    raise _err(where, f"{_q(cell)}: the game has no moves")
                if pending is not None:
                    raise _err(where, f"{_q(cell)}: the double on line {acts[-1].line} is not answered")
                if dropped is not None:
                    if col == dropped:
                        raise _err(where, f"{_q(cell)} stands in the column of the player who dropped")
                    if pts != cube and not (and_match and pts < cube):
                        raise _err(where, f"{_q(cell)} disagrees with the cube: a dropped double "
                                          f"to {2 * cube} wins {cube} point{'s' if cube != 1 else ''}")
                elif pts % cube or not 1 <= pts // cube <= 3:
                    if not (and_match and mat.match_length and pts < 3 * cube):
                        raise _err(where, f"{_q(cell)} disagrees with the cube at {cube}: a game wins "
                                          f"{cube}, {2 * cube} or {3 * cube} points")
                game.winner, game.points, game.result_line, game.and_match = col, pts, k + 1, and_match
                continue
            if dropped is not None:
                raise _err(where, f"{_q(cell)} follows the dropped double on line {acts[-1].line}")
            if acts and acts[-1].player == col:
                raise _err(where, f"{_q(cell)}: the {('left', 'right')[col]} column acts twice in a row "
                                  f"(line {acts[-1].line} was also its)")
            if not acts and kind != "move":
                raise _err(where, f"{_q(cell)}: a game opens with the opening roll, not a cube action")
            if kind == "move":
                if pending is not None:
                    raise _err(where, f"{_q(cell)}: the double on line {acts[-1].line} needs 'Takes' or 'Drops' first")
                if not acts and val[0] == val[1]:
                    raise _err(where, f"{_q(cell)}: the opening roll is never a double (ties are rolled again)")
            elif kind == "double":
                if pending is not None:
                    raise _err(where, f"{_q(cell)}: the double on line {acts[-1].line} needs 'Takes' or 'Drops' first")
                if val != 2 * cube:
                    raise _err(where, f"{_q(cell)} disagrees with the cube at {cube}: expected 'Doubles => {2 * cube}'")
                pending = col
            else:
                if pending is None:
                    raise _err(where, f"{_q(cell)} answers no double")
                pending = None
                if kind == "take":
                    cube *= 2
                else:
                    dropped = col
            acts.append(MatAction(col, kind, val if kind == "move" else None, " ".join(cell.split()), k + 1,
                                  val if kind == "double" else 0))
        k += 1
    if not game.actions:
        raise _err(f"game {number}, line {gline}", "the game has no moves")
    if dropped is not None and game.winner is None:
        raise _err(f"game {number}, line {game.actions[-1].line}", "a dropped double needs the doubler's 'Wins' line")
    game._end = k                                   # type: ignore[attr-defined]
    return game


# ------------------------------------------------------------------------------------------------
# replay
# ------------------------------------------------------------------------------------------------
@dataclass
class MatReplay:
    """One game of a ``.mat`` played again: player 0 is the left column, player 1 the right.

    ``decisions[k]`` is the state the k-th decision was taken in and ``moves[k]`` the decision taken
    (a checker ``Move`` or a ``CubeAction``, "roll" decisions included); the states are the game's
    own (``backgammon:cube=money``, or ``backgammon:match=L`` for a match file), so in a match they
    carry the score before this game and the Crawford flag. ``final`` is the last state reached:
    the terminal state (money play, a match's last game), the next game's opening (a match game
    that does not end the match: its score holds this game's points), or the unfinished position
    of a resigned game. ``end`` is the state this game ended in (the finished position or the
    passed double; for a resignation the unfinished position; None for an unfinished game)."""
    game_number: int
    states: list[Any]              # every state, from the opening chance node to the last
    decisions: list[Any]           # the states at which the players decided, in order
    moves: list[Any]               # the decision taken at each (CubeAction or checker Move)
    texts: list[str]               # each move in the game's notation ("roll", "24/13", "double")
    actions: list[int]             # the index in MatGame.actions behind each move (-1: an implied "roll")
    outcome: Any                   # engine.game.Outcome in points of this game (the file's), None if unfinished
    jacoby: bool | None            # which rule fitted the result: True / False, None if both or no result
    checker_plays: int
    match_length: int = 0          # the file's match length (0: money play)
    score: tuple[int, int] = (0, 0)    # the match score before this game (left, right); money: the session's
    crawford: bool = False         # this game is the Crawford game (inferred: see crawford_game)
    post_crawford: bool = False    # a side is 1-away and this is no Crawford game: the cube is back
                                   # (CubefulBackgammon.post_crawford; so is a 1-point match)
    resigned: bool = False         # the game ended by resignation: the 'Wins' line came before the end
    end: Any = None                # the state this game ended in (see above)

    @property
    def final(self) -> Any:
        return self.states[-1]


def jf_to_gnubg(play: str) -> str:
    """Jellyfish steps → text ``parse_move`` reads: ``25/22 6/0 13/7*`` → ``bar/22 6/off 13/7*``;
    an empty play → ``pass``."""
    out = []
    for tok in play.split():
        parts = []
        for pt in tok.split("/"):
            star = "*" if pt.endswith("*") else ""
            base = pt.rstrip("*")
            mult = ""
            if "(" in base:
                base, mult = base.split("(", 1)
                mult = "(" + mult
            parts.append({"25": "bar", "0": "off"}.get(base, base) + star + mult)
        out.append("/".join(parts))
    return " ".join(out) or "pass"


def crawford_game(mat: MatFile, game_number: int) -> bool:
    """Whether game ``game_number`` of a match file is the Crawford game, which a ``.mat`` does not
    say: it is when a side's score is L-1 in this game and in no earlier game of the file. The
    file's first game with a side at L-1 is taken for the Crawford game when the file has no earlier
    game to tell (a file that starts at 4-2 of a 5-point match may start after it: then a double
    in that game is refused); a first game with both sides at L-1 is post-Crawford, and the first
    game of a 1-point match is no Crawford game (no side has reached 1-away)."""
    L = mat.match_length
    if not L or L < 2 or not 1 <= game_number <= len(mat.games):
        return False
    scores = mat.games[game_number - 1].scores
    if L - 1 not in scores:
        return False
    if game_number == 1:
        return scores != (L - 1, L - 1)
    return all(L - 1 not in g.scores for g in mat.games[:game_number - 1])


def _match_game(mat: MatFile, where: str) -> Any:
    from engine.registry import load_game
    L = mat.match_length
    if not L:
        return load_game("backgammon", cube="money")
    if L > 25:
        raise TdplayError(f"{where}: a {L} point match: this project plays matches of 1 to 25 points "
                          "(backgammon:match=1..25)")
    return load_game("backgammon", match=L)


def _pts(n: int) -> str:
    return f"{n} point{'s' if n != 1 else ''}"


def replay_mat(mat: MatFile, game_number: int, game: Any = None) -> MatReplay:
    """Play game ``game_number`` (1-based) of ``mat`` again, checking every move and the result: a
    money session on ``backgammon:cube=money``, a match file on ``backgammon:match=L`` from the
    game's score (the default ``game`` picks which); the left column is player 0. A ``Wins`` line
    before the game is over is the loser's resignation (of 1, 2 or 3 times the cube)."""
    from engine.game import CHANCE
    from .cubeful import CENTRED, DECIDE, OFFERED, PASS, PLAY, ROLL, TAKE, CubeState, DOUBLE

    if not 1 <= game_number <= len(mat.games):
        raise TdplayError(f"game {game_number}: the file has {len(mat.games)} game(s)")
    mg = mat.games[game_number - 1]
    L = mat.match_length
    G = game if game is not None else _match_game(mat, f"game {game_number}, line {mg.line}")
    if getattr(G, "match_length", 0) != L or not hasattr(G, "base"):
        have = f"backgammon:match={G.match_length}" if getattr(G, "match_length", 0) else \
            "backgammon:cube=money" if hasattr(G, "base") else "a game without the cube"
        want = f"backgammon:match={L}" if L else "backgammon:cube=money"
        raise TdplayError(f"game {game_number}, line {mg.line}: the file is "
                          f"{f'a {L} point match' if L else 'a money session'}, played on {want}, "
                          f"not on {have}")
    side = ("left", "right")
    crawford = crawford_game(mat, game_number)
    s = G.new_initial_state()
    if L:
        if max(mg.scores) >= L:
            raise _err(f"game {game_number}, line {mg.players_line}",
                       f"the score {mg.scores[0]}-{mg.scores[1]} has already won the {L} point match")
        s = CubeState(s.pos, score=(mg.scores[0], mg.scores[1]), crawford=crawford)
    post = bool(G.post_crawford(s)) if L else False
    states, decisions, moves, texts, idx = [s], [], [], [], []
    plays = 0
    ended = False                           # the replay reached TERMINAL or the next game's opening
    end = None

    def where(a: MatAction) -> str:
        return f"game {game_number}, line {a.line}"

    def decide(m: Any, i: int) -> None:
        nonlocal s, ended, end
        before = s
        decisions.append(s)
        moves.append(m)
        texts.append(G.format_move(s, m))
        idx.append(i)
        s = G.afterstate(s, m)
        states.append(s)
        if G.current_player(s) == TERMINAL or (L and s.pos.turn < 0):
            ended = True
            if G.current_player(s) == TERMINAL:
                end = s
            elif m == PASS:             # a match's next game: the state the game ended in, as money play has it
                end = replace(before, dropped=1 - before.pos.turn)
            else:
                end = CubeState(G.base.afterstate(before.pos, m, check=False), before.cube, before.owner, PLAY,
                                score=before.score, crawford=before.crawford)

    for i, a in enumerate(mg.actions):
        if ended:
            raise _err(where(a), f"{_q(a.text)} follows the end of the game")
        if a.kind == "move":
            if i == 0:
                hi, lo = max(a.dice), min(a.dice)
                s = G.apply_chance(s, (hi, lo) if a.player == 0 else (lo, hi))
            else:
                if s.phase == DECIDE:
                    if s.turn != a.player:
                        raise _err(where(a), f"{_q(a.text)}: it is the {side[s.turn]} column's turn")
                    decide(ROLL, -1)
                if G.current_player(s) != CHANCE or s.turn != a.player:
                    raise _err(where(a), f"{_q(a.text)}: it is not the {side[a.player]} column's turn to roll")
                s = G.apply_chance(s, a.dice)
            states.append(s)
            play = a.text.split(":", 1)[1].strip()
            try:
                m = G.parse_move(s, jf_to_gnubg(play))
            except TdplayError as e:
                raise _err(where(a), f"{_q(a.text)} is not a legal play: {e}") from None
            decide(m, i)
            plays += 1
        elif a.kind == "double":
            if s.phase not in (DECIDE, PLAY) or s.turn != a.player or (
                    s.phase == PLAY and G.current_player(s) != CHANCE):
                raise _err(where(a), f"{_q(a.text)}: it is not the {side[a.player]} column's turn to roll")
            if s.phase != DECIDE:
                if s.crawford:
                    raise _err(where(a), f"{_q(a.text)}: no doubling in the Crawford game (score "
                                         f"{s.score[0]}-{s.score[1]} of a {L} point match, a side 1-away "
                                         "for the first time in the file)")
                why = "the cube is the opponent's" if s.owner not in (CENTRED, a.player) else "the cube is at its limit"
                raise _err(where(a), f"{_q(a.text)}: the {side[a.player]} column may not double ({why})")
            decide(DOUBLE, i)
        else:
            if s.phase != OFFERED or G.current_player(s) != a.player:
                raise _err(where(a), f"{_q(a.text)} answers no double")
            decide(TAKE if a.kind == "take" else PASS, i)

    info = dict(match_length=L, score=(mg.scores[0], mg.scores[1]), crawford=crawford, post_crawford=post)
    last = mg.actions[-1]
    if mg.winner is None:
        if ended:
            raise _err(f"game {game_number}, line {last.line}", "the game is over here, yet no 'Wins' line follows")
        if L and game_number < len(mat.games):
            raise _err(f"game {game_number}, line {last.line}", "the game has no result, yet a game follows it")
        return MatReplay(game_number, states, decisions, moves, texts, idx, None, None, plays, **info)
    wl = f"game {game_number}, line {mg.result_line}"
    cell = f"'Wins {_pts(mg.points)}{' and the match' if mg.and_match else ''}'"
    v = float(mg.points)
    if not ended:                       # the loser resigned: a single, gammon or backgammon at the cube
        c = s.cube
        if mg.points not in (c, 2 * c, 3 * c) and not (mg.and_match and L and mg.points < 3 * c):
            raise _err(wl, f"{cell}: the game is not over, and a resignation with the cube at {c} gives "
                           f"{c}, {2 * c} or {3 * c} points")
        o = Outcome(returns=(v, -v) if mg.winner == 0 else (-v, v), winner=mg.winner, reason="resigned")
        _check_next(mat, game_number, mg.winner, mg.points, mg.result_line)
        return MatReplay(game_number, states, decisions, moves, texts, idx, o, None, plays, resigned=True,
                         end=s, **info)
    if end.dropped >= 0:
        winner, reason, full = 1 - end.dropped, "dropped", {False: end.cube}
    else:
        ob = G.base.outcome(end.pos)
        base = int(abs(ob.returns[0]))
        winner, reason, full = ob.winner, ob.reason, {False: base * end.cube}
        if not L:
            full[True] = (1 if end.cube == 1 and end.owner == CENTRED else base) * end.cube
    if winner != mg.winner:
        raise _err(wl, f"{cell} stands in the {side[mg.winner]} column, but the {side[winner]} column won")
    fits = [j for j, p in full.items() if p == mg.points or (mg.and_match and L and mg.points < p)]
    if not fits:
        want = " or ".join(sorted({str(p) for p in full.values()}))
        raise _err(wl, f"{cell} differs from the replay: the {side[winner]} column wins a {reason} "
                       f"with the cube at {end.cube}, {want} point(s)")
    if L and s.pos.turn < 0:            # the game's own next opening: the points it counted
        got = s.score[winner] - mg.scores[winner]
        if got != full[False]:
            raise _err(wl, f"{cell}: the match game counted {_pts(got)} to the {side[winner]} column")
    jac = fits[0] if len(fits) == 1 and len(full) == 2 else None
    _check_next(mat, game_number, winner, full[False], mg.result_line)
    outcome = Outcome(returns=(v, -v) if winner == 0 else (-v, v), winner=winner, reason=reason)
    return MatReplay(game_number, states, decisions, moves, texts, idx, outcome, jac, plays, end=end, **info)


def _check_next(mat: MatFile, n: int, winner: int, points: int, line: int) -> None:
    """In a match, the next game's score line must be this game's score plus the points it won
    (uncapped, as the match game counts them), and no game follows one that won the match."""
    L = mat.match_length
    if not L:
        return
    mg = mat.games[n - 1]
    score = list(mg.scores)
    score[winner] += points
    if n >= len(mat.games):
        return
    nxt = mat.games[n]
    if score[winner] >= L:
        raise _err(f"game {n + 1}, line {nxt.line}", f"the match to {L} is over after game {n} "
                                                     f"({score[0]}-{score[1]}), yet game {n + 1} follows")
    if tuple(score) != nxt.scores:
        raise _err(f"game {n + 1}, line {nxt.players_line}",
                   f"the score {nxt.scores[0]}-{nxt.scores[1]} does not follow game {n}: "
                   f"{mg.scores[0]}-{mg.scores[1]} and {_pts(points)} to the {('left', 'right')[winner]} "
                   f"column make {score[0]}-{score[1]}")
