"""Figures and widgets: frames and many-hot channels, training curves and embeddings,
action fields and step counts, the interval plots of the studies, and the ipywidgets
rollout viewer. One function, ``visgail.plots.frames.save_figure``, writes files.
"""
