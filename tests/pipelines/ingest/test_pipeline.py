import pytest

from cbet_pipeline.data import column_to_numpy
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.pipelines import ingest
from tests.pipelines.conftest import run_in_memory


def test_ingest_turns_recordings_into_tables_and_a_figure(ingested):
    tables = ingested["play_tables"]
    assert tables.episodes.num_rows == 8
    assert column_to_numpy(tables.steps, "state").shape == (tables.steps.num_rows, 4)
    assert set(tables.episodes.column("split").to_pylist()) == {"train", "validation"}
    assert ingested["ingest_metrics"]["frames"] == tables.steps.num_rows
    assert ingested["play_data_plot"].get_axes() is not None


@pytest.mark.slow
def test_ingest_refuses_recordings_of_another_dataset(collected, params):
    """As block push, the toy's recordings lack its cameras, and, cameras aside, its sizes."""
    blockpush = dataset_description("blockpush")
    inputs = {"dataset_description": blockpush, "raw_recordings": collected["raw_recordings"],
              "params:ingest": params["ingest"]}  # fmt: skip
    with pytest.raises(ValueError, match=r"episode_000000: camera '(overhead|front)' is missing"):
        run_in_memory(ingest.create_pipeline(), inputs)
    inputs["params:ingest"] = {**params["ingest"], "required_cameras": []}
    with pytest.raises(ValueError, match="recorded states have 4 dims and actions 3"):
        run_in_memory(ingest.create_pipeline(), inputs)
