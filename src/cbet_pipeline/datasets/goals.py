"""Goal sets as the object evaluation uses, stored as the versioned goal-set JSON file."""

from cbet_pipeline.datasets.base import ObjectFileDataset
from cbet_pipeline.evaluation.goals import GoalSet


class GoalSetDataset(ObjectFileDataset):
    """`GoalSet` <-> its JSON file (format checked on load, written atomically)."""

    object_type = GoalSet
    produced_by = "evaluate"
