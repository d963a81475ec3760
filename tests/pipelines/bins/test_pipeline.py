import numpy as np

from cbet_pipeline.models.bins import ActionBins


def test_bins_are_fitted_on_the_training_actions(binned, params):
    bins = binned["action_bins"]
    assert isinstance(bins, ActionBins) and bins.centers.shape == (params["bins"]["k"], 3)
    assert binned["action_bins_artifact"] is bins and np.isfinite(bins.centers).all()
    assert binned["bins_mlflow_metrics"]["k"]["value"] == params["bins"]["k"]
