"""Reproduction of the paper's evaluation in simulation: the methods and their ablation,
trials in worker processes, metrics (pose deviation on time scaled to 16 s, a fiducial
marker measurement), tables and plots. Start with `run_experiment` or `unsnap experiment`."""

from unsnap.experiments.methods import ABLATION, PAPER_METHODS, MethodSpec, resolve_methods

__all__ = ["ABLATION", "PAPER_METHODS", "MethodSpec", "resolve_methods"]
