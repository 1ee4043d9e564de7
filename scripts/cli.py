"""The ``tdplay`` command: train, play, arena, bench, perft, moves, experiment, demo.

Every subcommand has ``--help`` with an example and ``--seed``, and exits non-zero with one line
(no traceback) on bad arguments or files.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Callable, Sequence

from engine.game import TdplayError
from engine.inputs import COUNT, SEED, at_least, out_dir, out_file, seconds

class CliError(TdplayError):
    pass


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage stays available through --help)."""

    def error(self, message: str):
        raise CliError(f"{message} (see --help)")


def parser(prog: str, description: str, example: str, extra: str = "") -> Parser:
    return Parser(prog=prog, description=description, epilog=f"{extra}example:\n  {example}",
                  formatter_class=argparse.RawDescriptionHelpFormatter)


def require_game(name: str) -> str:
    """``name`` if it is a registered game; one line naming the games otherwise (an experiment's
    environment, such as the random walk, is not a game to play, train or match)."""
    from engine.registry import environment_names, game_names
    games = ", ".join(game_names())
    if name in environment_names():
        raise CliError(f"{name!r} is the environment of an experiment (see 'tdplay experiment --help'), "
                       f"not a game; games: {games}")
    if name not in game_names():
        raise CliError(f"unknown game {name!r}; known games: {games}")
    return name


def game_arg(text: str) -> tuple[str, dict]:
    """A game named on the command line, with its parameters: ``checkers:rules=openspiel`` ->
    ("checkers", {"rules": "openspiel"}) typed by the game's constructor; one line for an unknown one."""
    from engine.registry import game_spec
    require_game(text.partition(":")[0].strip())
    return game_spec(text)


def _bound(command: Callable[..., int], game: str, name: str, params: dict) -> Callable[[list[str]], int]:
    """A game's own subcommand, handed the game parameters given with its name (if it takes them)."""
    import inspect
    if not params:
        return command
    if "game_params" not in inspect.signature(command).parameters:
        raise CliError(f"'tdplay {name} {game}' takes no game parameters")
    return lambda argv: command(argv, game_params=params)


def _with_services(command: Callable[..., int]) -> Callable[..., int]:
    """``command`` handed the services of the layers above the games if it asks for them (engine.commands)."""
    import functools
    import inspect
    if "services" not in inspect.signature(command).parameters:
        return command

    @functools.wraps(command)
    def run(argv: list[str], **keywords) -> int:
        return command(argv, services=services(), **keywords)
    return run


def services():
    """What a game's command may use from eval (engine.commands.Services)."""
    from engine.commands import Services
    from eval.evaluation import evaluate_agent
    from eval.stats import mean_ci
    from eval.tournament import Tournament, TournamentConfig

    def tournament(game, progress=None, players=None, **config):
        return Tournament(game, TournamentConfig(**config), progress=progress, players=players)

    def trainer(game, learner, on_chunk=None, seconds=None, **config):
        from training.trainer import SelfPlayTrainer, TrainConfig
        return SelfPlayTrainer(game, learner, TrainConfig(**config), evaluation=evaluate_agent, on_chunk=on_chunk,
                               seconds=seconds)

    return Services(tournament=tournament, mean_ci=mean_ci, trainer=trainer)


def game_commands(game: str) -> dict[str, Callable[..., int]]:
    """The subcommands (moves, perft, bench, convert ...) the game declares (``Game.commands``), and
    ``play``, which every game has (the one terminal loop, scripts.play)."""
    from engine.registry import load_game
    from scripts.play import play_command
    commands = {word: _with_services(command) for word, command in load_game(game).commands().items()}
    commands["play"] = lambda argv, game_params=None, **io: play_command(game, argv, game_params=game_params, **io)
    return commands


def games_with(command: str) -> list[str]:
    from engine.registry import game_names
    return [g for g in game_names() if command in game_commands(g)]


def help_of(command: Callable[[list[str]], int], argv: Sequence[str] = ("--help",)) -> str:
    """What ``command(argv)`` prints (its --help)."""
    import contextlib
    import io
    text = io.StringIO()
    try:
        with contextlib.redirect_stdout(text):
            command(list(argv))
    except SystemExit:
        pass
    return text.getvalue()


def help_examples(text: str) -> list[str]:
    """The example command lines of a --help text (``example:`` / ``examples:`` and the lines under it)."""
    import re
    found, inside = [], False
    for line in text.splitlines():
        m = re.match(r"\s*examples?:\s*(.*)$", line)
        if m:
            inside = True
            found += [m.group(1).strip()] if m.group(1).strip() else []
        elif inside and line.startswith(" ") and line.strip():
            found.append(line.strip())
        else:
            inside = False
    return found


def _dispatch(command: str, argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        games = games_with(command)
        extra = " (or 'all')" if command == "bench" else ""
        examples = [e for g in games for e in help_examples(help_of(game_commands(g)[command]))[:1]]
        print(f"usage: tdplay {command} GAME{extra} [options]\n\ngames with '{command}': {', '.join(games) or 'none yet'}\n"
              f"run 'tdplay {command} GAME --help' for the options"
              + ("\n\nexamples:\n" + "\n".join(f"  {e}" for e in examples) if examples else ""))
        return 0 if argv else 2
    game, rest = argv[0].partition(":")[0].strip(), argv[1:]
    if command == "bench" and game == "all":
        status = 0
        for name in games_with("bench"):
            print(f"== {name}", flush=True)
            status |= int(_bound(game_commands(name)["bench"], name, "bench", {})(rest) or 0)
        return status
    game, params = game_arg(argv[0])
    cmds = game_commands(game)
    if command not in cmds:
        raise CliError(f"'tdplay {command}' is not available for {game}")
    return int(_bound(cmds[command], game, command, params)(rest) or 0)


def _stop_like_ctrl_c() -> None:
    """``kill PID`` (SIGTERM) and ``kill -INT PID`` stop any command as Ctrl-C does, even one started
    in the background, where the shell has SIGINT ignored: a training run ends at once with its last
    checkpoint intact, an arena or benchmark with the games played so far in its results file, each
    with the message that says how to resume."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():   # called from a thread (a test): leave them
        return

    def stop(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _train_help(game: str, learner: str = "game") -> tuple[str, str]:
    """(the settings of ``game``'s learner, one line each with its default; its example command)."""
    from training.learner import learner_settings
    from engine.registry import load_game
    rows, example = learner_settings(_learner_factory(game, learner), load_game(game))
    rows = [(k, str(d).lower() if isinstance(d, bool) else d, text) for k, d, text in rows]   # as --set reads them
    width = max((len(f"{k}={d}") for k, d, _ in rows), default=0)
    lines = [f"{game} {'mlp ' if learner == 'mlp' else ''}settings (--set KEY=VALUE, repeatable; default shown):"]
    lines += [f"  {f'{k}={d}':<{width}}  {text}" for k, d, text in rows]
    example = (example or "tdplay train GAME --games 1000 --out runs/GAME").replace("GAME", game)
    return "\n".join(lines) + "\n\n", example


def cmd_train(argv: list[str]) -> int:
    extra, example = "", "tdplay train backgammon --games 20000 --out runs/bg --eval-every 5000"
    if argv and not argv[0].startswith("-") and any(x in ("-h", "--help") for x in argv[1:]):
        learner = "mlp" if "--learner=mlp" in argv or ["--learner", "mlp"] in map(list, zip(argv, argv[1:])) \
            else "game"
        extra, example = _train_help(require_game(argv[0].partition(":")[0].strip()), learner)
    elif argv and argv[0] in ("-h", "--help"):
        from engine.registry import game_names
        extra = (f"'tdplay train GAME --help' lists GAME's learner settings; games: {', '.join(game_names())}\n\n")
    p = parser("tdplay train", "Train an agent by TD(λ) self-play; checkpoints, resume, metrics, evaluation.",
               example, extra)
    p.add_argument("game", help="GAME or GAME:key=value,... (the game's parameters, e.g. rules=openspiel)")
    p.add_argument("--games", type=COUNT, help="total games of the run (default: the game's own)")
    p.add_argument("--out", help="run folder (checkpoint, metrics.csv, model, learning_curve.png)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out from its checkpoint, with the settings it was started with "
                        "(its config.json: learner, --set values, seed, chunk, periods, games); what is given "
                        "again must agree with them, except --games (a new total)")
    p.add_argument("--seed", type=SEED, default=None, help="default 0 (on --resume: the run's)")
    p.add_argument("--chunk", type=COUNT, help="games per learner call")
    p.add_argument("--checkpoint-every", type=COUNT, help="games between checkpoints")
    p.add_argument("--checkpoint-minutes", type=float, default=5.0,
                   help="also checkpoint at the first chunk end this many minutes after the last checkpoint "
                        "(default 5; 0 = by games only)")
    p.add_argument("--eval-every", type=at_least(0), help="games between evaluations (0 = none)")
    p.add_argument("--eval-games", type=COUNT)
    p.add_argument("--eval-opponent", help="agent spec to evaluate against")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="learner setting, repeatable ('tdplay train GAME --help' lists them)")
    p.add_argument("--learner", choices=["game", "mlp"], default="game",
                   help="game: the game's own learner (default); mlp: the generic torch TD(λ) learner on the "
                        "game's encoder ('tdplay train GAME --learner mlp --help' lists its settings)")
    p.add_argument("--no-tensorboard", action="store_true")
    p.add_argument("--no-plot", action="store_true", help="no learning_curve.png (metrics.csv has its figures)")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    if not 0 <= a.checkpoint_minutes < float("inf"):
        raise CliError(f"--checkpoint-minutes must be a number of minutes >= 0, got {a.checkpoint_minutes:g}")
    from engine.registry import load_game
    from eval.evaluation import evaluate_agent
    from training.trainer import SelfPlayTrainer, TrainConfig, chunk_line
    from engine.params import parse_setting
    name, game_params = game_arg(a.game)
    out = a.out or os.path.join("runs", name)
    out_dir(out)
    game = load_game(name, **game_params)
    saved = _saved_run(out) if a.resume else None
    learner_kind = a.learner
    if saved is not None and not _given(argv, "--learner"):
        learner_kind = saved["train"].get("extra", {}).get("learner", "game")
    make_learner = _learner_factory(name, learner_kind)
    overrides = dict(parse_setting(item, "--set") for item in a.set)
    learner = None
    if saved is not None:          # the run's own settings, for those not given again
        from engine.params import current_names
        from training.learner import learner_settings
        known = {key for key, _, _ in learner_settings(make_learner, game)[0]}
        theirs = {k: v for k, v in current_names(saved.get("learner", {})).items() if k in known}
        try:
            learner, defaults = make_learner(game, **{**theirs, **overrides})
        except TdplayError:        # a saved value this learner no longer takes: the resume check names it
            learner = None
    if learner is None:
        learner, defaults = make_learner(game, **overrides)
    cfg = TrainConfig(**defaults)
    cfg.out = out
    cfg.seed = a.seed if a.seed is not None else (saved["train"].get("seed", 0) if saved else 0)
    if saved is not None:
        for field_name in ("games", "chunk", "checkpoint_every", "eval_every", "eval_games", "eval_opponent"):
            if field_name in saved["train"]:
                setattr(cfg, field_name, saved["train"][field_name])
    for field_name, value in (("games", a.games), ("chunk", a.chunk), ("checkpoint_every", a.checkpoint_every),
                              ("eval_every", a.eval_every), ("eval_games", a.eval_games),
                              ("eval_opponent", a.eval_opponent)):
        if value is not None:
            setattr(cfg, field_name, value)
    cfg.extra = {**cfg.extra, "learner": learner_kind}
    cfg.checkpoint_minutes = a.checkpoint_minutes
    cfg.tensorboard = not a.no_tensorboard
    cfg.plot = not a.no_plot
    cfg.progress = not a.no_progress
    trainer = SelfPlayTrainer(game, learner, cfg, evaluation=evaluate_agent)
    try:
        summary = trainer.run(resume=a.resume)
    except KeyboardInterrupt:
        saved = trainer.checkpoint_games
        if saved is None:
            what = "nothing was saved (no checkpoint yet); run the same command again to start over"
        elif saved == trainer.games_played:
            what = (f"the checkpoint holds all {saved} games played ({trainer.checkpoint_path}); "
                    f"continue with --resume --out {cfg.out}")
        else:
            what = (f"stopped at once inside a chunk: the games after the checkpoint's {saved} are not kept; "
                    f"continue with --resume --out {cfg.out}")
        print(f"\ninterrupted: {what}", file=sys.stderr)
        return 130
    last = f"; last chunk: {chunk_line(summary, game.num_players == 1)}" if summary else " (nothing left to play)"
    print(f"trained {trainer.games_played:,} games; model: {trainer.model_path}{last}")
    return 0


def _saved_run(out: str) -> dict | None:
    """The ``config.json`` of the run in ``out`` (what ``--resume`` continues with), or None."""
    import json
    path = os.path.join(out, "config.json")
    try:
        with open(path) as f:
            saved = json.load(f)
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as e:
        raise CliError(f"{path}: cannot read the run's settings ({e})") from None
    if not isinstance(saved, dict) or not isinstance(saved.get("train"), dict):
        raise CliError(f"{path}: not a tdplay run's config.json")
    return saved


def _given(argv: Sequence[str], flag: str) -> bool:
    return any(x == flag or x.startswith(flag + "=") for x in argv)


def _learner_factory(game_name: str, learner: str = "game"):
    """The learner factory ``tdplay train`` uses: the game's own (its ``learner`` capability) or, with
    ``--learner mlp`` or for a game without one, the generic torch TD(λ) learner on its encoder."""
    from engine.game import GameBase
    from engine.registry import load_game
    game = load_game(game_name)
    own = game.learner() if learner == "game" and isinstance(game, GameBase) else None
    if own is not None:
        return own
    from training.selfplay import make_learner
    return make_learner


def _play_help() -> str:
    """What each game's ``tdplay play GAME`` takes, read from its --help (so it cannot drift)."""
    import re
    from engine.registry import game_names
    from scripts.play import play_command
    lines = []
    for game in game_names():
        page = help_of(lambda argv: play_command(game, argv))
        invocations = [ln.strip().split("  ")[0] for ln in page.splitlines() if ln.startswith("  -")]
        names = [o for o in dict.fromkeys(re.findall(r"--[a-z][a-z-]*", " ".join(invocations))) if o != "--help"]
        lines.append(f"  {game:<11} {' '.join(names)}")
    if not lines:
        return ""
    return ("every game has its own play options; 'tdplay play GAME --help' shows them:\n"
            + "\n".join(lines) + "\n\n")


def cmd_play(argv: list[str]) -> int:
    from scripts.play import play_command
    if argv and not argv[0].startswith("-"):
        name, params = game_arg(argv[0])
        return play_command(name, argv[1:], game_params=params)
    p = parser("tdplay play", "Play a game against an agent in the terminal (one loop for every game; each game\n"
               "adds its own options, prompt words and board).",
               "tdplay play checkers --agent alphabeta:depth=6 --seat 0", _play_help())
    p.add_argument("game", help="GAME or GAME:key=value,... (game parameters)")
    from engine.registry import game_names
    named = [i for i, x in enumerate(argv) if x.partition(":")[0].strip() in game_names()]
    if not named or any(x in ("-h", "--help") for x in argv[:named[0]]):
        game_arg(p.parse_known_args(argv)[0].game)   # --help, or the one line of a missing or unknown game
    name, params = game_arg(argv[named[0]])
    return play_command(name, argv[:named[0]] + argv[named[0] + 1:], game_params=params)


def cmd_arena(argv: list[str]) -> int:
    p = parser("tdplay arena", "Round robin (or gauntlet with --vs) of agents: seats swapped, chance paired, "
               "openings balloted;\nresults appended to DIR/results.jsonl as each game ends (rerun to resume), "
               "a report.md with\ncross-table and Elo ratings, a PNG chart and PDN / .mat exports in --out.",
               "tdplay arena backgammon --agents pubeval random --games 200 --workers 2 --out runs/arena-bg --seed 1\n"
               "  tdplay arena checkers --agents random alphabeta:depth=4 --sprt 0,50 --out runs/sprt\n"
               "  tdplay arena 2048 --agents random heuristic --games 50 --out runs/arena-2048\n"
               "  tdplay arena backgammon --agents pubeval random --games 40 --bench   # speed-up and overhead\n"
               "  tdplay arena checkers --agents random random --games 10   # an agent against itself: random#1, random#2\n"
               "  tdplay arena othello --agents heuristic:depth=2 openspiel:mcts,sims=200 --native --games 20 --out runs/native")
    p.add_argument("game", help="GAME or GAME:key=value,... (the game's parameters, e.g. rules=openspiel)")
    p.add_argument("--agents", nargs="+", required=True, metavar="SPEC", help="agent specs, e.g. random pubeval")
    p.add_argument("--games", type=COUNT, default=None,
                   help="games per pair (one-player games: per agent); default 100, with --sprt at most 10000")
    p.add_argument("--vs", metavar="SPEC", help="gauntlet: every agent plays only this baseline (rated 0)")
    p.add_argument("--workers", type=COUNT, default=1, help="processes (or Ray tasks) playing games at once")
    p.add_argument("--backend", choices=("local", "ray"), default="local")
    p.add_argument("--ray-address", help="Ray cluster address for --backend ray (default: a local Ray)")
    p.add_argument("--out", help="results folder (results.jsonl, report.md, chart, exports); rerun to resume")
    p.add_argument("--sprt", metavar="ELO0,ELO1", help="sequential test between the two agents (alpha = beta = 0.05)")
    p.add_argument("--openings", metavar="FILE", help="one start position per line in the game's text format")
    p.add_argument("--bootstrap", type=at_least(0), default=200,
                   help="bootstrap resamples for the rating intervals (0: none)")
    p.add_argument("--bench", action="store_true", help="measure the arena's overhead and its speed-up with workers")
    p.add_argument("--native", action="store_true",
                   help="--agents SPEC openspiel:mcts,sims=N: play in OpenSpiel's own game (its C++ states; "
                        "games to DIR/native.jsonl)")
    p.add_argument("--seed", type=SEED, default=0)
    a = p.parse_args(argv)
    name, game_params = game_arg(a.game)
    if a.out and not a.bench:
        out_dir(a.out)
    from scripts.arena import label_entries, run_arena, run_native
    agents, vs = label_entries(a.agents, a.vs)
    try:
        if a.native:
            if a.vs or a.sprt or a.bench or a.workers != 1 or game_params:
                raise TdplayError("--native takes --agents SPEC openspiel:mcts,..., --games, --seed, --out and "
                                  "--openings only")
            return run_native(name, a.agents, a.games, a.out, a.seed, a.openings)
        return run_arena(name, agents, a.games, a.out, a.seed, vs=vs, workers=a.workers, backend=a.backend,
                         ray_address=a.ray_address, sprt=a.sprt, openings=a.openings, bench=a.bench,
                         bootstrap=a.bootstrap, game_params=game_params)
    except KeyboardInterrupt:
        if a.bench:
            print("\ninterrupted", file=sys.stderr)
        elif a.out:
            print(f"\ninterrupted: the games played so far are in {os.path.join(a.out, 'results.jsonl')}; "
                  "run the same command again to continue", file=sys.stderr)
        else:
            print("\ninterrupted (without --out nothing is kept)", file=sys.stderr)
        return 130


def cmd_replay(argv: list[str]) -> int:
    p = parser("tdplay replay", "Show a recorded arena game move by move and verify it reaches its recorded outcome.",
               "tdplay replay runs/arena-bg/results.jsonl 3\n  tdplay replay runs/sprt/results.jsonl 0 --export pdn")
    p.add_argument("file", help="an arena results.jsonl (or the --out folder)")
    p.add_argument("game_no", type=int, help="the game number (its id in the file)")
    p.add_argument("--no-boards", action="store_true", help="moves only")
    p.add_argument("--delay", type=seconds(), default=0.0, help="seconds to pause after each move")
    p.add_argument("--export", metavar="FORMAT",
                   help="print the game in one of its game's record formats (such as pdn or mat)")
    p.add_argument("--seed", type=SEED, default=None, help="unused: a replay uses the seeds recorded with the game")
    a = p.parse_args(argv)
    path = os.path.join(a.file, "results.jsonl") if os.path.isdir(a.file) else a.file
    from scripts.replay import run_replay
    return run_replay(path, a.game_no, boards=not a.no_boards, delay=a.delay, export=a.export)


EXPERIMENTS = {   # name: (default runs, default episodes, default figure, what it shows)
    "random-walk": (100, 10, "random_walk.png", "online TD(λ) on the 19-state random walk (Sutton & Barto Fig. 12.6)"),
    "mountain-car": (100, 50, "mountain_car.png", "Sarsa(λ) with tile coding on Mountain Car (Fig. 12.10)"),
    "acrobot": (20, 500, "acrobot.png", "Sarsa(λ) with 48 tilings on the Acrobot (Sutton 1996)"),
    "cacla": (10, 300, "cacla.png", "CACLA against CMA-ES on Pendulum-v1 (van Hasselt & Wiering)"),
}


def _figure_format(path: str) -> str:
    """The image format a figure file's name asks for; one line if it names none the plotter writes."""
    from matplotlib.backend_bases import FigureCanvasBase
    formats = FigureCanvasBase.get_supported_filetypes()
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in formats:
        raise CliError(f"--out {path}: {'.' + ext + ' is not an image format' if ext else 'no file extension'}; "
                       f"give a name ending in .png (or {', '.join('.' + f for f in sorted(formats) if f != 'png')})")
    return ext


def cmd_experiment(argv: list[str]) -> int:
    p = parser("tdplay experiment", "Textbook experiments on the TD(λ) core:\n"
               + "\n".join(f"  {k:<13} {v[3]}; {v[0]} runs x {v[1]} episodes" for k, v in EXPERIMENTS.items()),
               "tdplay experiment random-walk --out random_walk.png\n  tdplay experiment mountain-car --runs 20")
    p.add_argument("name", choices=list(EXPERIMENTS))
    p.add_argument("--runs", type=COUNT, default=None, help="independent runs (default: the experiment's)")
    p.add_argument("--episodes", type=COUNT, default=None, help="episodes per run (default: the experiment's)")
    p.add_argument("--out", default=None, help="PNG of the results (default: NAME.png with _ for -)")
    p.add_argument("--seed", type=SEED, default=0)
    a = p.parse_args(argv)
    runs, episodes, out, _ = EXPERIMENTS[a.name]
    runs, episodes, out = a.runs or runs, a.episodes or episodes, a.out or out
    out_file(out)
    _figure_format(out)
    if os.path.dirname(out):
        os.makedirs(os.path.dirname(out), exist_ok=True)
    if a.name == "random-walk":
        from training.random_walk import plot, run
        result = run(runs=runs, episodes=episodes, seed=a.seed)
        print("online TD(λ), 19-state random walk, RMS error over the first "
              f"{episodes} episodes and {runs} runs (best α per λ):")
        print(result.table())
        plot(result, out)
    else:
        from training import control_experiments as ce
        if a.name == "mountain-car":
            result = ce.mountain_car(runs=runs, episodes=episodes, seed=a.seed)
            print(f"Sarsa(λ), replacing traces, 8 tilings, mountain car: steps per episode over the first "
                  f"{episodes} episodes and {runs} runs, by α × 8:")
            print(result.table())
            ce.plot_mountain_car(result, out)
        elif a.name == "acrobot":
            result = ce.acrobot(runs=runs, episodes=episodes, seed=a.seed)
            print(result.table())
            ce.plot_curves(result, out, log_y=True)
        else:
            result = ce.cacla(runs=runs, episodes=episodes, seed=a.seed)
            print(result.table())
            ce.plot_curves(result, out, log_x=True)
    print(f"figure: {out}")
    return 0


def cmd_demo(argv: list[str]) -> int:
    p = parser("tdplay demo", "The main job on shipped defaults: a short arena for every game that ships one.",
               "tdplay demo --games 20")
    p.add_argument("--games", type=int, default=None, help="games per match (default: each game's own)")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    if a.games is not None and a.games < 1:
        raise CliError(f"--games must be at least 1, got {a.games}")
    from scripts.demo import run_demo
    return run_demo(a.games, a.seed, services())


def cmd_warmup(argv: list[str]) -> int:
    p = parser("tdplay warmup", "Compile every game's numba kernels once, into the cache folder for this version of the\n"
               "sources (engine.kernel_cache); make setup runs it. Where the cache is warm it returns at once.",
               "tdplay warmup\n  tdplay warmup backgammon --force\n  tdplay warmup --check")
    p.add_argument("games", nargs="*", metavar="GAME", help="games to warm (default: every game)")
    p.add_argument("--force", action="store_true", help="run each game's warm-up even where its kernels are cached")
    p.add_argument("--check", action="store_true", help="only show the cache folder and which games are warm")
    p.add_argument("--seed", type=int, default=0, help="unused: the warm-up is always the same")
    a = p.parse_args(argv)
    from engine import kernel_cache
    from engine.registry import game_names
    for g in a.games:
        if g not in game_names():
            raise CliError(f"unknown game {g!r}; known games: {', '.join(game_names())}")
    if a.check:
        kernel_cache.report(a.games or None)
        return 0
    return 1 if kernel_cache.warm(a.games or None, force=a.force) else 0


def _kernel_notice(command: str, rest: list[str]) -> None:
    """Have the command say so, on stderr, if it must compile numba kernels (engine.kernel_cache)."""
    if command == "warmup" or any(x in ("-h", "--help") for x in rest):
        return
    from engine import kernel_cache
    from engine.registry import game_names
    if command == "demo" or (command == "bench" and rest[:1] == ["all"]):
        kernel_cache.announce_compiles(game_names())
    else:
        game = rest[0].partition(":")[0] if rest else ""
        kernel_cache.announce_compiles([game] if game in game_names() else [])


COMMANDS: dict[str, tuple[Callable[[list[str]], int], str]] = {
    "train": (cmd_train, "train an agent by TD(λ) self-play"),
    "play": (cmd_play, "play against an agent in the terminal"),
    "arena": (cmd_arena, "play agents against each other and report results"),
    "replay": (cmd_replay, "show a recorded arena game move by move"),
    "bench": (lambda argv: _dispatch("bench", argv), "measure speed (move generation, training, search)"),
    "perft": (lambda argv: _dispatch("perft", argv), "count move-tree leaves"),
    "moves": (lambda argv: _dispatch("moves", argv), "list the legal moves of a position"),
    "convert": (lambda argv: _dispatch("convert", argv), "convert model files to and from other programs' formats"),
    "experiment": (cmd_experiment, "textbook experiments (random-walk, mountain-car, acrobot, cacla)"),
    "demo": (cmd_demo, "short arenas of the shipped agents"),
    "warmup": (cmd_warmup, "compile the numba kernels once (make setup runs it)"),
}


def usage() -> str:
    lines = ["usage: tdplay COMMAND [options]   (tdplay COMMAND --help for each)", "", "commands:"]
    lines += [f"  {name:<11} {text}" for name, (_, text) in COMMANDS.items()]
    from engine.registry import game_names
    own: dict[str, list[str]] = {}
    for g in game_names():          # commands only some games declare (tdplay bearoff backgammon ...)
        for word in game_commands(g):
            if word not in COMMANDS:
                own.setdefault(word, []).append(g)
    if own:
        lines += ["", "game commands:"] + [f"  {w:<11} {', '.join(gs)}" for w, gs in sorted(own.items())]
    lines += ["", f"games: {', '.join(game_names())}", "", "tdplay --version prints the version"]
    return "\n".join(lines)


def version() -> str:
    from importlib.metadata import PackageNotFoundError, version as dist_version
    try:
        return f"tdplay {dist_version('tdplay')}"
    except PackageNotFoundError:
        return "tdplay (not installed: no version)"


def main(argv: Sequence[str] | None = None) -> int:
    from_command_line = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0 if argv else 2
    if argv[0] in ("--version", "-V"):
        print(version())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS and not name.startswith("-") and games_with(name):
        command = lambda rest: _dispatch(name, rest)   # noqa: E731  (a word only some game declares)
    elif name not in COMMANDS:
        print(f"tdplay: unknown command {name!r}; commands: {', '.join(COMMANDS)}", file=sys.stderr)
        return 2
    else:
        command = COMMANDS[name][0]
    _stop_like_ctrl_c()
    try:
        if from_command_line:
            _kernel_notice(name, rest)
        return command(rest)
    except TdplayError as e:
        print(f"tdplay {name}: error: {e}", file=sys.stderr)
        return 2
    except (FileNotFoundError, PermissionError, IsADirectoryError) as e:
        print(f"tdplay {name}: error: {e.strerror}: {e.filename}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"tdplay {name}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 1


if __name__ == "__main__":
    sys.exit(main())
