"""Ecosystem adapters: PettingZoo and OpenSpiel views of tdplay games, OpenSpiel bots as tdplay
agents, and tdplay agents inside OpenSpiel's own games. Game-specific pieces live with their game:
the Gymnasium 2048 env (``games.g2048.gym_env``, ``tdplay/2048-v0``) and the conversions from each
OpenSpiel native game (``games/*/openspiel_bridge.py``, found through ``Game.openspiel_bridge()``).

Nothing here is imported by ``import engine``; each module imports its library only when used:

- ``engine.adapters.codec``            sub-action codecs (full plays <-> fixed ``Discrete(N)`` ids)
- ``engine.adapters.pettingzoo_env``   AEC envs ``backgammon_v0``, ``checkers_v0``
- ``engine.adapters.openspiel_game``   ``tdplay_backgammon``, ``tdplay_checkers``, ``tdplay_2048``
- ``engine.adapters.openspiel_agents`` ``openspiel:mcts,sims=N`` / ``openspiel:random`` agents and
  ``play_native``: tdplay agents playing OpenSpiel's own ``backgammon``, ``checkers``, ``2048``
"""
