"""Models: the C-BeT network, its losses and sampling, and k-means action bins."""

from cbet_pipeline.models.bins import ActionBins, fit_action_bins, plot_action_bins
from cbet_pipeline.models.cbet import CBeT, CBeTConfig, bet_loss, focal_loss, nearest_bin, sample_actions

__all__ = [
    "ActionBins",
    "CBeT",
    "CBeTConfig",
    "bet_loss",
    "fit_action_bins",
    "focal_loss",
    "nearest_bin",
    "plot_action_bins",
    "sample_actions",
]
