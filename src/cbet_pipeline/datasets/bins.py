"""Action bins as the object the stages use, stored as the bins stage's JSON file."""

from cbet_pipeline.datasets.base import ObjectFileDataset
from cbet_pipeline.models.bins import ActionBins


class ActionBinsDataset(ObjectFileDataset):
    """`ActionBins` <-> `action_bins.json` (validated on load, written atomically)."""

    object_type = ActionBins
    produced_by = "bins"
