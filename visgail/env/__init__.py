"""The world: the paper's 11 games, their rules and renderer, the gymnasium envs, the
heading-following expert and its datasets (Sections 3.1, 3.5 and 4.2).

Nothing here learns. Imports flow one way: ``constants`` <- ``games`` <- ``render`` <-
``world`` <- ``maze_env`` / ``expert`` <- ``datasets``.
"""
