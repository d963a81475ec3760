from cbet_pipeline.recording import RecordingSet, read_episode


def test_collect_records_the_datasets_play_in_the_raw_format(collected):
    recordings = collected["raw_recordings"]
    assert isinstance(recordings, RecordingSet)
    episodes = sorted(recordings.root.glob("episode_*"))
    assert len(episodes) == 8 and collected["collect_metrics"]["episodes"] == 8
    episode = read_episode(episodes[0])
    assert episode.state.shape[1] == 4 and episode.action.shape[1] == 3
    assert set(collected["collect_mlflow_metrics"]) == set(collected["collect_metrics"])
