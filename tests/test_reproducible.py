"""The same configuration run twice from scratch, in two fresh processes whose random state
differs before the run, gives the same bits: C-BeT weights and loss history, BYOL encoder
weights, and rollout scores."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

from tests.conftest import PROJECT_ROOT

RUN = """
    import hashlib, json, sys, random
    from pathlib import Path
    import numpy as np
    import torch

    out, noise = Path(sys.argv[1]), int(sys.argv[2])
    torch.rand(noise); np.random.rand(noise); random.random()  # each process starts in another state

    def digest(folder):
        return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(Path(folder).rglob("*")) if p.is_file()}

    from cbet_pipeline.data.windows import split_arrays
    from cbet_pipeline.models.bins import fit_action_bins
    from cbet_pipeline.fitting import fit_policy
    from cbet_pipeline.models.training import TrainConfig
    from tests.models.test_windows_and_bins import make_tables
    steps, episodes = make_tables()
    bins = fit_action_bins(split_arrays(steps, episodes, "train")["actions"], k=4)
    model = dict(window=3, goal_length=2, n_layer=1, n_head=2, n_embd=16, dropout=0.1, offset_loss_scale=1.0)
    fitted = fit_policy(steps, episodes, bins.centers, model, TrainConfig(epochs=2, batch_size=8, lr=1e-3,
                        validation_batches=2, num_threads=1))
    fitted.policy.save(out / "policy")

    from cbet_pipeline.data import IngestConfig, ingest_recordings
    from cbet_pipeline.encoders.byol import BYOLConfig, BYOLTrainConfig
    from cbet_pipeline.encoders.features import VisualObservationConfig
    from cbet_pipeline.encoders.fit import fit_visual_encoder
    from cbet_pipeline.recording import CameraSpec, EpisodeWriter
    rng = np.random.default_rng(0)
    for e in range(2):
        with EpisodeWriter(out / "raw" / f"episode_{e}", "test/Env-v0", 10, e, [CameraSpec("cam", 32, 32)]) as w:
            for t in range(6):
                w.add_step(t / 10, rng.normal(size=16), rng.normal(size=2), {"cam": rng.integers(0, 255, (32, 32, 3), dtype=np.uint8)})
    tables = ingest_recordings(out / "raw", IngestConfig(workers=1, validation_fraction=0.0))
    encoder, byol_history, _ = fit_visual_encoder(
        tables.steps, tables.episodes, out / "raw", VisualObservationConfig(cameras=("cam",), proprio_indices=(0,)),
        BYOLConfig(projector_hidden=32, predictor_hidden=32, projection_dim=16),
        BYOLTrainConfig(steps=2, batch_size=4, num_threads=1), max_frames=12)
    encoder.save(out / "encoder")

    from cbet_pipeline.evaluation.goals import GoalSet
    from cbet_pipeline.envs.registry import dataset_description
    from cbet_pipeline.evaluation.rollout import run_rollouts
    from tests.evaluation.policies import RandomModePolicy
    BLOCKPUSH = dataset_description("blockpush")
    n = 3
    goals = GoalSet("validation", np.arange(n), [f"e{i}" for i in range(n)], np.arange(n) + 7,
                    np.zeros((n, 3, 16)), np.zeros((n, 2)), np.zeros(n), np.zeros((n, 16)))
    result = run_rollouts(RandomModePolicy(), goals, BLOCKPUSH, rollouts_per_goal=2, max_steps=60, workers=1, seed=5,
                          progress=False)

    print(json.dumps({
        "policy": digest(out / "policy"), "history": fitted.result.history,
        "encoder": digest(out / "encoder"), "byol_history": byol_history,
        "rollouts": result.to_frame().to_csv(index=False),
    }))
"""


@pytest.mark.slow
def test_two_fresh_runs_give_the_same_bits(tmp_path):
    script = textwrap.dedent(RUN)
    env = {**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}
    procs = [
        subprocess.Popen([sys.executable, "-c", script, str(tmp_path / f"run{i}"), str(noise)], cwd=PROJECT_ROOT,
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for i, noise in enumerate((3, 11))
    ]  # fmt: skip
    outputs = []
    for proc in procs:
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, stderr[-3000:]
        outputs.append(json.loads(stdout.strip().splitlines()[-1]))
    first, second = outputs
    assert set(first["policy"]) == {"config.json", "model.pt"}
    for key in ("policy", "history", "encoder", "byol_history", "rollouts"):
        assert first[key] == second[key], f"{key} differs between two fresh runs"
    assert not any(
        "per_s" in line for line in (tmp_path / "run0/policy/config.json").read_text().splitlines()
    )
