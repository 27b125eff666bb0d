"""The studies: one module per experiment of the notebooks (the expert's record, action
fields over the grid, t-SNE embeddings, coverage, the target agent, the reward ablation,
linear probes, the multi-task agent), plus resumable seed sweeps and bootstrap statistics.

A study calls ``visgail.learn`` and ``visgail.env`` and returns JSON-ready dicts; it draws
nothing (``visgail.plots`` does).
"""
