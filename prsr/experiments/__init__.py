"""Experiments a user runs on top of the library: the paper's reproduction
(:mod:`prsr.experiments.evaluation`), the unloading loop and study
(:mod:`prsr.experiments.unload`) and their metrics (:mod:`prsr.experiments.metrics`).

They import the stages (scene, sim, learning, inference, decision); no stage imports them.
"""
