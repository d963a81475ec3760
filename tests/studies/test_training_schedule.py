"""The convergence-curve study's pieces that need no training: its parameters and digests."""

import pytest

from studies.training_schedule import folder_digest, link_tree, main, schedule_params

pytestmark = pytest.mark.slow  # the studies' own pieces (studies/), not the library's


def test_a_schedule_overrides_only_what_it_names():
    assert schedule_params("blockpush", 25, 1, None, None, None) == (
        "blockpush.train.optimization.epochs=25,blockpush.train.optimization.num_threads=1"
    )
    assert schedule_params("kitchen", 5, None, 128, 0.002, 100).split(",") == [
        "kitchen.train.optimization.epochs=5",
        "kitchen.train.optimization.batch_size=128",
        "kitchen.train.optimization.lr=0.002",
        "kitchen.train.optimization.warmup_steps=100",
    ]
    assert schedule_params("blockpush", 20, None, None, 0.002, None, seed=1).split(",") == [
        "blockpush.train.optimization.epochs=20",
        "blockpush.train.optimization.seed=1",
        "blockpush.train.optimization.lr=0.002",
    ]


def test_linked_inputs_have_the_sources_bytes_and_the_digest_sees_a_changed_file(tmp_path):
    source = tmp_path / "source"
    (source / "bins").mkdir(parents=True)
    (source / "bins" / "action_bins.json").write_text("[1, 2]")
    (source / "steps.parquet").write_bytes(b"\x00\x01")
    link_tree(source, tmp_path / "copy")
    assert folder_digest(tmp_path / "copy") == folder_digest(source)
    (tmp_path / "copy" / "steps.parquet").unlink()  # a new file, not a write through the shared link
    (tmp_path / "copy" / "steps.parquet").write_bytes(b"\x00\x02")
    assert folder_digest(tmp_path / "copy") != folder_digest(source)


def test_a_project_without_its_play_data_is_refused_before_any_copy(tmp_path):
    with pytest.raises(FileNotFoundError, match="data/01_raw/blockpush is missing"):
        main(["--root", str(tmp_path), "--epochs", "1", "--workdir", str(tmp_path / "work")])
    assert not (tmp_path / "work" / "epochs-1").exists()
