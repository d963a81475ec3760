"""How precisely must an observation place the blocks for goal-conditioned pushing?

The visual C-BeT of the `visual` chain scores far below the state-based one although its
embeddings tell block states apart. This study separates "the embeddings are not precise
enough" from "the policy cannot use them": it trains the state-based C-BeT recipe
(`conf/base/parameters_train.yml`, yaw left out) on states whose block xy are

- `exact`: the simulator's positions;
- `noise`: the positions plus Gaussian noise of `--sigma` metres per coordinate, drawn
  afresh for every frame, in training and in the rollouts;
- `readout`: a ridge read-out of the positions from the camera embeddings of the encode
  stage (`BlockReadout`, fitted on the training split), in training and in the rollouts,
  where both cameras are rendered and embedded at every step.

Goals are the same kind of observation of the goal episodes' final frames. Run from a
project whose `dvc repro encode` (and `bins`) has run:

    python -m studies.block_precision --mode readout --epochs 30 --goals 20

It prints one JSON line (scores, losses, the read-out's held-out error) and appends it to
`--out` (default data/08_reporting/blockpush/visual/block_precision.jsonl).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.data.tables import column_to_numpy, read_mapped_table, read_play_tables
from cbet_pipeline.encoders.diagnostic import BlockReadout
from cbet_pipeline.encoders.features import EMBEDDING_DIM, VisualEncoder, observation_matrix
from cbet_pipeline.encoders.fit import split_row_mask
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.models.bins import ActionBins
from cbet_pipeline.pipelines.train.config import TrainStageConfig
from cbet_pipeline.policy import VisualPolicy
from studies.parameters import stage_parameters
from studies.records import report_record

TASK = dataset_description("blockpush")
BLOCKS_XY = list(TASK.probe_dims)  # the blocks' xy

MODES = ("exact", "noise", "readout")
STATE_KEEP_WITHOUT_YAW = [0, 1, 3, 4, 6, 7, 8, 9]  # blocks' xy, effector, effector target


class BlockStateObservation:
    """The 16-D state with the blocks' xy replaced as the study's mode says.

    Stands in for a `VisualEncoder` inside a `VisualPolicy`, so the rollouts render and embed
    the cameras exactly as the visual chain's do."""

    obs_dim = 16

    def __init__(
        self, mode: str, encoder: VisualEncoder, readout: BlockReadout | None, sigma: float, seed: int
    ):
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; known: {MODES}")
        if mode == "readout" and readout is None:
            raise ValueError("readout mode needs a fitted BlockReadout")
        self.mode, self.encoder, self.readout, self.sigma = mode, encoder, readout, sigma
        self.cameras = encoder.cameras if mode == "readout" else ()
        self.rng = np.random.default_rng(seed)

    @property
    def byol_configs(self) -> dict:
        """The encoders of the cameras it reads (their frame size is what rollouts render)."""
        return {c: self.encoder.byol_configs[c] for c in self.cameras}

    def replace_blocks(self, states: np.ndarray, embeddings: np.ndarray | None) -> np.ndarray:
        out = np.asarray(states, np.float32).copy()
        if self.mode == "noise":
            out[:, BLOCKS_XY] += self.rng.normal(0.0, self.sigma, (len(out), len(BLOCKS_XY)))
        elif self.mode == "readout":
            out[:, BLOCKS_XY] = self.readout(embeddings)
        return out

    def encode(self, images: dict[str, np.ndarray], states: np.ndarray) -> np.ndarray:
        embeddings = None
        if self.mode == "readout":
            embeddings = np.concatenate([self.encoder.embed(c, images[c]) for c in self.cameras], axis=1)
        return self.replace_blocks(states, embeddings)


def run_study(
    mode: str,
    sigma: float = 0.0,
    epochs: int = 30,
    goals: int = 20,
    threads: int = 2,
    seed: int = 0,
    root: str | Path = ".",
) -> dict:
    """Train and evaluate one setting; returns its figures."""
    root = Path(root)
    torch.set_num_threads(threads)
    recipe = TrainStageConfig.from_params(stage_parameters(root, "train")).recipe.overridden({
        "model": {"obs_keep": STATE_KEEP_WITHOUT_YAW},  # a read-out gives positions, not yaw
        "optimization": {"epochs": epochs, "num_threads": threads, "seed": seed},
    })  # fmt: skip
    tables = read_play_tables(root / "data/02_intermediate/blockpush")
    steps, episodes = tables.steps, tables.episodes
    bins = ActionBins.from_dict(
        json.loads((root / "data/06_models/blockpush/bins/action_bins.json").read_text())
    )
    encoder = VisualEncoder.load(root / "data/06_models/blockpush/visual_encoder")
    states = column_to_numpy(steps, "state").astype(np.float32)
    readout, readout_mae, embeddings = None, float("nan"), None
    if mode == "readout":
        features = read_mapped_table(root / "data/04_feature/blockpush/step_features.arrow")
        embeddings = observation_matrix(features, steps, encoder.config)[
            :, : EMBEDDING_DIM * len(encoder.cameras)
        ]
        train_rows = split_row_mask(steps, episodes, "train")
        held_out = split_row_mask(steps, episodes, "validation")
        readout = BlockReadout.fit(embeddings[train_rows], states[train_rows], TASK.probe_dims)
        readout_mae = readout.error(embeddings[held_out], states[held_out])
    observation = BlockStateObservation(mode, encoder, readout, sigma, seed)
    observations = observation.replace_blocks(states, embeddings)
    t0 = time.perf_counter()
    fitted = recipe.fit(steps, episodes, bins.centers, observations=observations)
    train_s = time.perf_counter() - t0
    if observation.cameras:
        policy = VisualPolicy(fitted.policy, observation)
    else:
        policy = StateObservationPolicy(fitted.policy, observation)
    camera_size = next(iter(encoder.byol_configs.values())).image_size  # the frames the encoders know
    config = EvaluateConfig(num_goals=goals, rollouts_per_goal=2, workers=min(2, threads), videos=0,
                            camera_size=camera_size, unconditional_reference=False, seed=seed)  # fmt: skip
    metrics = evaluate_goal_conditioned(policy, TASK, steps, episodes, config, None, observations).metrics
    final = fitted.result.history[-1]
    return {
        "mode": mode, "sigma_m": sigma, "epochs": epochs, "goals": goals, "seed": seed,
        "readout_block_xy_mae_m": readout_mae,
        "heldout_goal_score": metrics["heldout_goal_score"], "train_goal_score": metrics["train_goal_score"],
        "train_class_loss": final.get("train_class_loss"), "validation_class_loss": final.get("validation_class_loss"),
        "train_s": round(train_s, 1),
    }  # fmt: skip


class StateObservationPolicy:
    """A state policy that sees the simulator's states through a `BlockStateObservation`."""

    def __init__(self, policy, observation: BlockStateObservation):
        self.policy, self.observation = policy, observation

    def __getattr__(self, name):
        return getattr(self.policy, name)

    def act_batch(self, observations, goals=None, labels=None, active=None):
        return self.policy.act_batch(
            self.observation.replace_blocks(observations, None), goals, labels, active=active
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mode", choices=MODES, required=True)
    parser.add_argument(
        "--sigma", type=float, default=0.0, help="noise std per coordinate, metres (mode noise)"
    )
    parser.add_argument("--epochs", type=int, default=30)
    parser.add_argument("--goals", type=int, default=20, help="held-out and training goals, 2 rollouts each")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--root", default=".", help="the project folder (conf/ and data/)")
    parser.add_argument("--out", default="data/08_reporting/blockpush/visual/block_precision.jsonl")
    args = parser.parse_args(argv)
    if args.mode == "noise" and args.sigma <= 0:
        parser.error("--mode noise needs --sigma > 0")
    result = run_study(args.mode, args.sigma, args.epochs, args.goals, args.threads, args.seed, args.root)
    report_record(result, Path(args.root) / args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
