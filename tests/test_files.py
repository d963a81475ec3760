import pytest

from cbet_pipeline.files import staged_directory


def test_staged_directory_replaces_on_success_and_keeps_the_old_on_error(tmp_path):
    target = tmp_path / "model"
    with staged_directory(target) as tmp:
        (tmp / "a.txt").write_text("first")
    assert (target / "a.txt").read_text() == "first"
    with pytest.raises(RuntimeError), staged_directory(target) as tmp:
        (tmp / "a.txt").write_text("half")
        raise RuntimeError("writer failed")
    assert (target / "a.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]  # no staging folders left
