"""The state-based policy: a trained network behind `act` / `act_batch`, with its own
observation history, normalisation and bin sampling; saved as a policy folder (`folder.py`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.data.windows import Normalizer, ObservationProcessor
from cbet_pipeline.files import staged_directory
from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.gcbc import GCBC, GCBCConfig
from cbet_pipeline.models.registry import architecture_of
from cbet_pipeline.policy.folder import (
    CONFIG_FILE,
    FORMAT_VERSION,
    WEIGHTS_FILE,
    checked_temperature,
    load_checked_folder,
    policy_folder,
)


class Policy:
    def __init__(
        self,
        model: CBeT | GCBC,
        normalizer: Normalizer,
        bin_centers: np.ndarray,
        temperature: float = 1.0,
        seed: int | None = None,
        metadata: dict | None = None,
    ):
        self.model = model.eval()
        self.config: CBeTConfig | GCBCConfig = model.config
        self.architecture = architecture_of(model)
        self.normalizer = normalizer
        self.bin_centers = torch.as_tensor(np.asarray(bin_centers, np.float32))
        self.temperature = float(temperature)
        self.metadata = dict(metadata or {})
        self.generator = torch.Generator()
        if seed is not None:
            self.generator.manual_seed(seed)
        self.processor = ObservationProcessor(normalizer, self.config.obs_keep, self.config.goal_keep)
        self._history: torch.Tensor | None = None
        self._filled = 0
        self._plans: torch.Tensor | None = None  # [N, P] a planning model's plan per env slot

    # ---------------------------------------------------------------- properties
    @property
    def goal_length(self) -> int:
        return self.config.goal_length

    @property
    def window(self) -> int:
        return self.config.window

    @property
    def obs_dim(self) -> int:
        return self.config.obs_dim

    @property
    def conditioning(self) -> str:
        """ "goal", "none" (BeT) or "label" (one-hot labels instead of goals)."""
        return self.config.conditioning

    @property
    def label_dim(self) -> int:
        return self.config.label_dim

    @property
    def cameras(self) -> tuple[str, ...]:
        """None: a state-based policy sees no camera (a `VisualPolicy` wraps one that does)."""
        return ()

    # ------------------------------------------------------------------ acting
    def seed(self, seed: int) -> None:
        """Reseed the action sampling, so rollouts repeat exactly."""
        self.generator.manual_seed(int(seed))

    def reset(self, num_envs: int = 1) -> None:
        """Forget the observation history; the next call starts `num_envs` new episodes."""
        self._history = torch.zeros(num_envs, self.window, self.obs_dim)
        self._filled = 0
        self._plans = None

    def _goal_tensor(self, goals: np.ndarray | None, n: int) -> torch.Tensor | None:
        if goals is None or self.config.conditioning != "goal":
            return None
        g = torch.as_tensor(np.asarray(goals, np.float32))
        if g.ndim == 2 and g.shape == (n, self.obs_dim):
            g = g[:, None, :].expand(n, self.goal_length, self.obs_dim)  # one frame per env, repeated
        if g.shape != (n, self.goal_length, self.obs_dim):
            raise ValueError(
                f"goals must be [N, G, obs_dim] = [{n}, {self.goal_length}, {self.obs_dim}] or [N, obs_dim], "
                f"got {tuple(g.shape)}"
            )
        if not torch.isfinite(g).all():
            raise ValueError("goals hold non-finite values")
        return self.processor.goals(g)

    @torch.no_grad()
    def act_batch(
        self,
        observations: np.ndarray,
        goals: np.ndarray | None = None,
        labels: np.ndarray | None = None,
        images: dict[str, np.ndarray] | None = None,
        active: np.ndarray | None = None,
    ) -> np.ndarray:
        """observations [N, obs_dim], goals [N, G, obs_dim] or [N, obs_dim] -> actions [N, A].
        `images` is not read: a state-based policy has no cameras. `active` [N] bool: the rows
        whose actions are wanted; the others (envs whose episode ended) get zeros and cost nothing
        but their history update."""
        obs = torch.as_tensor(np.asarray(observations, np.float32))
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"observations must be [N, {self.obs_dim}], got {tuple(obs.shape)}")
        if not torch.isfinite(obs).all():
            raise ValueError("observations hold non-finite values")
        n = obs.shape[0]
        if self._history is None or self._history.shape[0] != n:
            self.reset(n)
        obs = self.processor.observations(obs)
        if self._filled == 0:
            self._history[:] = obs[:, None, :]  # pad the first window with the first observation
        else:
            self._history = torch.cat([self._history[:, 1:], obs[:, None, :]], dim=1)
        self._filled += 1
        goal = self._goal_tensor(goals, n)
        label = None if labels is None else torch.as_tensor(np.asarray(labels, np.float32))
        if self.conditioning == "label" and label is None:
            raise ValueError(f"this policy is label-conditioned: pass labels [N, {self.label_dim}]")
        if active is not None:  # only the rows still wanted; the others' actions stay zero
            rows = torch.as_tensor(np.flatnonzero(np.asarray(active, bool)))
            actions = torch.zeros(n, self.config.action_dim)
            if len(rows):
                actions[rows] = self._act(self._history[rows], None if goal is None else goal[rows],
                                          None if label is None else label[rows], rows)  # fmt: skip
            return actions.numpy()
        return self._act(self._history, goal, label, torch.arange(n)).numpy()

    def _act(
        self, history: torch.Tensor, goal: torch.Tensor | None, label: torch.Tensor | None, rows: torch.Tensor
    ) -> torch.Tensor:
        """The actions of env slots `rows`. A planning model (one with `plan`: relay imitation's
        subgoal, `models/plans.py`) plans at the episode's first step and every
        `replan_every` steps after it, and acts on the plan its slot holds in between."""
        model = self.model
        if not hasattr(model, "plan"):
            return model.act(history, goal, label, self.bin_centers, self.temperature, self.generator)
        since = (
            self._filled - 1
        ) % model.replan_every  # steps since the last plan (all slots reset together)
        if since == 0 or self._plans is None:
            plans = model.plan(history, goal, self.generator)
            if self._plans is None:
                self._plans = torch.zeros(self._history.shape[0], plans.shape[-1])
            self._plans[rows] = plans
        return model.act_planned(history, goal, self._plans[rows], since)

    def act(
        self, observation: np.ndarray, goal: np.ndarray | None = None, label: np.ndarray | None = None
    ) -> np.ndarray:
        """One environment: observation [obs_dim], goal [G, obs_dim] or [obs_dim] -> action [A]."""
        goals = None
        if goal is not None:
            goal = np.asarray(goal, np.float32)
            if goal.ndim == 1:
                goal = np.repeat(goal[None], self.goal_length, axis=0)
            goals = goal[None]
        labels = None if label is None else np.asarray(label, np.float32)[None]
        return self.act_batch(np.asarray(observation, np.float32)[None], goals, labels)[0]

    # ------------------------------------------------------------- save / load
    def save(self, model_dir: str | Path) -> Path:
        """Write config.json + model.pt into `model_dir`, replacing it atomically."""
        model_dir = Path(model_dir)
        with staged_directory(model_dir) as tmp:
            payload = {
                "format_version": FORMAT_VERSION,
                "architecture": self.architecture,
                "model": json.loads(self.config.to_json()),
                "normalizer": self.normalizer.to_dict(),
                "bin_centers": self.bin_centers.tolist(),
                "temperature": self.temperature,
                "metadata": self.metadata,
            }
            (tmp / CONFIG_FILE).write_text(json.dumps(payload, indent=1))
            torch.save(self.model.state_dict(), tmp / WEIGHTS_FILE)
        return model_dir

    @classmethod
    def load(cls, source: str | Path, temperature: float | None = None, seed: int | None = None) -> Policy:
        """From a model folder, or an MLflow URI (`runs:/<id>/policy`, `models:/<name>/<version>`).

        Everything is checked here, so a damaged folder fails now, naming the file and the
        field, rather than at the first `act`. A local folder must itself hold config.json.
        """
        model_dir = policy_folder(source, CONFIG_FILE, beside=WEIGHTS_FILE)
        model, normalizer, bin_centers, saved_temperature, metadata = load_checked_folder(model_dir)
        if temperature is not None:
            temperature = checked_temperature(temperature, "temperature")
        return cls(
            model,
            normalizer,
            bin_centers,
            temperature=saved_temperature if temperature is None else temperature,
            seed=seed,
            metadata=metadata,
        )
