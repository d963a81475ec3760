"""Time the authors' C-BeT training step (github jeffacce/play-to-policy) on random data beside
ours (`benchmarks.bench.bench_train_step`, which also gathers its batches with the window
sampler), in the same process, alternating rounds so that both see the same machine; prints each
round's samples/s and the median ratio (`speedup_vs_authors`).

None of their code lives here: `--authors-repo` is a checkout (or `git archive` export) of their
repository (written against commit 709b5d1dbfab, 2023-03-01), and this script imports from it

- `models.latent_generators.mingpt.MinGPT`: their minGPT trunk (`models.libraries.mingpt.model.GPT`)
  with the bin classification + per-bin offset head, focal loss and prepended goal tokens;
- `models.action_ae.discretizers.k_means.KMeansDiscretizer`: turns each step's actions into
  (bin, offset) targets, as their training loop does on every batch;
- `MinGPT.get_optimizer` -> `GPT.configure_optimizers`: AdamW, decay / no-decay groups.

One timed step is the body of `Workspace.train_prior` in their train.py, with the identity
observation encoder of their configs: zero_grad, encode the actions into latents, forward with the
goal window prepended and their loss (`get_latent_and_loss`), backward, clip_grad_norm_ at 1.0,
optimizer step. Data loading is not included. Hyper-parameters are those of their
configs/train_*_future_cond.yaml and configs/state_prior/mingpt_*_future_cond_best.yaml (lr 1e-4,
weight decay 0, betas 0.9/0.999, dropout 0.1 everywhere, focal gamma 2), except that block push uses
our bench's window of 5 (their config says window_size 3).

Their package imports things the training step never uses: `utils/__init__.py` imports pynvml
(and calls nvmlInit, which fails without an NVIDIA driver) and wandb; those two are replaced by
empty stand-ins while their modules load, and so are prettytable, matplotlib and tqdm when they
are not installed. einops is needed for real (their forward calls einops.rearrange); it is not a
dependency of this project, so install it somewhere and pass that folder with --extra-path, e.g.
`.venv/bin/pip install --target /work/authors/pydeps einops`.

    git clone https://github.com/jeffacce/play-to-policy /tmp/play-to-policy
    .venv/bin/pip install --target /tmp/authors-deps einops==0.8.2
    .venv/bin/python -m benchmarks.authors_cbet --authors-repo /tmp/play-to-policy \\
        --extra-path /tmp/authors-deps

In-process: `authors_samples_per_s(Path(repo), "kitchen", extra_paths=[...])`.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
import time
import types
from collections.abc import Sequence
from pathlib import Path

import numpy as np

# isort: off
import cbet_pipeline  # noqa: F401  (first: it sets GOMP_SPINCOUNT before torch loads OpenMP, as every run of ours does)
import torch
# isort: on

from benchmarks.bench import bench_train_step

# obs_dim, action_dim, bins, window, goal tokens, layers, heads, width; goal_dim is their env
# config's (unused with prepended goals, which have the observation's size).
SHAPES = {
    "blockpush": dict(obs_dim=16, action_dim=2, n_bins=24, window=5, goal_length=3, n_layer=4, n_head=4, n_embd=72,
                      offset_loss_scale=1e5, goal_dim=4),
    "kitchen": dict(obs_dim=60, action_dim=9, n_bins=64, window=10, goal_length=10, n_layer=6, n_head=6, n_embd=120,
                    offset_loss_scale=1e3, goal_dim=7),
}  # fmt: skip
TRAIN = dict(
    learning_rate=1e-4, weight_decay=0.0, betas=(0.9, 0.999), grad_norm_clip=1.0, focal_loss_gamma=2.0
)

_THEIR_TOP_LEVEL = ("models", "utils")  # their packages' top-level names, imported absolutely
_ALWAYS_STUBBED = ("pynvml", "wandb")  # imported at their top level, never used by a training step
_STUBBED_IF_MISSING = ("prettytable", "matplotlib", "matplotlib.pyplot", "tqdm")
_loaded: dict[Path, types.SimpleNamespace] = {}


class _Stub(types.ModuleType):
    """A stand-in module: any attribute is a callable that does nothing (pynvml.nvmlInit) or, for
    names the step never reaches, a placeholder that is never called."""

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        return lambda *args, **kwargs: None


def _owned(name: str, roots: Sequence[str]) -> bool:
    return any(name == r or name.startswith(r + ".") for r in roots)


def load_authors(repo: Path, extra_paths: Sequence[Path] = ()) -> types.SimpleNamespace:
    """Import MinGPT and KMeansDiscretizer from their repository at `repo`.

    Their modules are imported under their own absolute names ("models", "utils"), then taken out
    of sys.modules again (with sys.path restored), so that nothing of theirs shadows a module of
    the calling process; the loaded classes keep their references and work as before."""
    repo = Path(repo).resolve()
    if repo in _loaded:
        return _loaded[repo]
    needed = [
        "models/latent_generators/mingpt.py",
        "models/libraries/mingpt/model.py",
        "models/action_ae/discretizers/k_means.py",
        "utils/__init__.py",
    ]
    missing = [p for p in needed if not (repo / p).is_file()]
    if missing:
        raise FileNotFoundError(f"{repo} is not a play-to-policy checkout: missing {missing}")
    for p in extra_paths:  # appended, kept: einops imports its torch backend lazily
        if str(p) not in sys.path:
            sys.path.append(str(p))
    if importlib.util.find_spec("einops") is None:
        raise ImportError(
            "the authors' model needs einops: `pip install --target DIR einops` and pass DIR "
            "with --extra-path (extra_paths=)"
        )

    stubs = tuple(_ALWAYS_STUBBED) + tuple(n for n in _STUBBED_IF_MISSING if _missing(n))
    swapped = _THEIR_TOP_LEVEL + stubs  # taken out of sys.modules while theirs load, then put back
    saved = {k: v for k, v in sys.modules.items() if _owned(k, swapped)}
    saved_path = list(sys.path)
    try:
        for k in saved:
            del sys.modules[k]
        for name in stubs:
            sys.modules[name] = _Stub(name)
        sys.path.insert(0, str(repo))
        mingpt = importlib.import_module("models.latent_generators.mingpt")
        k_means = importlib.import_module("models.action_ae.discretizers.k_means")
        for name, module in [("mingpt", mingpt), ("k_means", k_means)]:
            if not str(Path(module.__file__).resolve()).startswith(str(repo)):
                raise ImportError(f"{name} was imported from {module.__file__}, not from {repo}")
    finally:
        sys.path[:] = saved_path
        for k in list(sys.modules):
            if _owned(k, swapped):
                del sys.modules[k]
        sys.modules.update(saved)
    loaded = types.SimpleNamespace(
        MinGPT=mingpt.MinGPT, KMeansDiscretizer=k_means.KMeansDiscretizer, stubbed=stubs
    )
    _loaded[repo] = loaded
    return loaded


def _missing(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is None
    except (ImportError, ValueError):
        return True


def build(repo: Path, shape: str, extra_paths: Sequence[Path] = ()):
    """Their state prior, discretizer (random bin centres) and optimizer at one of SHAPES."""
    s = SHAPES[shape]
    authors = load_authors(repo, extra_paths)
    discretizer = authors.KMeansDiscretizer(
        action_dim=s["action_dim"], num_bins=s["n_bins"], device="cpu", predict_offsets=True
    )
    # what fit_discretizer would leave behind; the centres' values do not change the step's cost
    discretizer.bin_centers = torch.randn(s["n_bins"], s["action_dim"])
    # as their train.py instantiates configs/state_prior/mingpt_*_future_cond_best.yaml
    prior = authors.MinGPT(
        input_dim=s["obs_dim"],
        n_layer=s["n_layer"],
        n_head=s["n_head"],
        n_embd=s["n_embd"],
        n_embd_is_per_head=False,
        block_size=s["window"],
        vocab_size=discretizer.num_latents,
        latent_dim=discretizer.latent_dim,
        action_dim=s["action_dim"],
        discrete_input=False,
        predict_offsets=True,
        offset_loss_scale=s["offset_loss_scale"],
        focal_loss_gamma=TRAIN["focal_loss_gamma"],
        goal_conditional="prepend",
        goal_dim=s["goal_dim"],
        goal_seq_len=s["goal_length"],
    )
    optimizer = prior.get_optimizer(
        learning_rate=TRAIN["learning_rate"], weight_decay=TRAIN["weight_decay"], betas=TRAIN["betas"]
    )
    return prior, discretizer, optimizer


def _random_batches(shape: str, batch_size: int, count: int = 8) -> list[tuple[torch.Tensor, ...]]:
    s = SHAPES[shape]
    return [
        (
            torch.randn(batch_size, s["window"], s["obs_dim"]),
            torch.randn(batch_size, s["window"], s["action_dim"]),
            torch.randn(batch_size, s["goal_length"], s["obs_dim"]),
        )
        for _ in range(count)
    ]


def train_step(prior, discretizer, optimizer, obs, actions, goal) -> torch.Tensor:
    """One step as in their Workspace.train_prior (identity observation encoder, frozen discretizer)."""
    optimizer.zero_grad(set_to_none=True)
    latent = discretizer.encode_into_latent(actions, obs)  # (bins [B, T, 1], offsets [B, T, A])
    latent = tuple(x.detach() for x in latent)
    _, loss, _ = prior.get_latent_and_loss(
        obs_rep=obs, target_latents=latent, goal=goal, return_loss_components=True
    )
    loss.backward()
    torch.nn.utils.clip_grad_norm_(prior.parameters(), TRAIN["grad_norm_clip"])
    optimizer.step()
    return loss.detach()


def authors_samples_per_s(
    repo: Path,
    shape: str,
    batch_size: int = 64,
    steps: int = 200,
    warmup: int = 20,
    threads: int = 2,
    extra_paths: Sequence[Path] = (),
) -> float:
    """Samples/s of the authors' full training step (no data loading) at SHAPES[shape]."""
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    prior, discretizer, optimizer = build(repo, shape, extra_paths)
    prior.train()
    batches = _random_batches(shape, batch_size)
    for i in range(warmup + steps):
        if i == warmup:
            t0 = time.perf_counter()
        loss = train_step(prior, discretizer, optimizer, *batches[i % len(batches)])
    elapsed = time.perf_counter() - t0
    if not torch.isfinite(loss):
        raise RuntimeError(f"the authors' loss is not finite at {shape}: {loss}")
    return steps * batch_size / elapsed


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--authors-repo", type=Path, required=True, help="checkout of jeffacce/play-to-policy"
    )
    parser.add_argument("--extra-path", type=Path, action="append", default=[],
                        help="folder appended to sys.path (where einops is installed); repeatable")  # fmt: skip
    parser.add_argument("--shape", choices=sorted(SHAPES), action="append", help="default: all shapes")
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3, help="ours then theirs, this many times")
    args = parser.parse_args(argv)
    for shape in args.shape or list(SHAPES):
        ours, theirs = [], []
        for r in range(args.rounds):
            ours.append(bench_train_step(shape, args.batch_size, args.steps, args.warmup, args.threads))
            theirs.append(authors_samples_per_s(args.authors_repo, shape, args.batch_size, args.steps, args.warmup,
                                                args.threads, args.extra_path))  # fmt: skip
            print(f"shape={shape} round={r} ours_samples_per_s={ours[-1]:.1f} authors_samples_per_s={theirs[-1]:.1f}",
                  flush=True)  # fmt: skip
        print(f"shape={shape} ours_median={np.median(ours):.1f} authors_median={np.median(theirs):.1f} "
              f"speedup_vs_authors={np.median(ours) / np.median(theirs):.2f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
