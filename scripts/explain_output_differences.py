"""Explain the differences the reproducibility study reports between two revisions' tiny
chains, for the outputs whose bytes are expected to change when a refactor renames or adds
fields: compares them value by value instead.

    python -m studies.reproducibility --env tiny --out /tmp/repro --against 42e46e1
    python scripts/explain_output_differences.py /tmp/repro/run1 /tmp/repro/run2

run1 is the newer revision. Prints one line per output and exits 1 if any differs in value.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch

REPORTS = "data/08_reporting/blockpush"
NEW_HISTORY_KEYS = ("train_action_error", "validation_action_error")  # added by issue 12


def _json(path: Path):
    return json.loads(path.read_text())


def _without(records: list[dict], keys: tuple[str, ...]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in keys} for r in records]


def explain(new: Path, old: Path) -> list[tuple[str, bool]]:
    checks = []
    bins = "data/06_models/blockpush/bins/action_bins.json"
    checks.append((f"{bins}: the same values", _json(new / bins) == _json(old / bins)))
    for name in ("goal_set_heldout", "goal_set_train"):
        a, b = _json(new / REPORTS / f"{name}.json"), _json(old / REPORTS / f"{name}.json")
        renamed = [{("outcome" if k == "block_target" else k): v for k, v in g.items()} for g in b["goals"]]
        same = a["goals"] == renamed and all(a[k] == b[k] for k in ("split", "goal_length", "selection_seed"))
        checks.append(
            (
                f"{name}.json: {b['format']} -> {a['format']}, goals equal with block_target named outcome",
                same,
            )
        )
    history = _without(_json(new / REPORTS / "train_history.json"), NEW_HISTORY_KEYS)
    checks.append(("train_history.json: equal but for the new action_error keys",
                   history == _json(old / REPORTS / "train_history.json")))  # fmt: skip
    checkpoint = "data/06_models/blockpush/checkpoints/cbet_last.pt"
    a, b = (torch.load(root / checkpoint, weights_only=False) for root in (new, old))
    same = all(torch.equal(a["model"][k], b["model"][k]) for k in b["model"]) and set(a["model"]) == set(
        b["model"]
    )
    same &= torch.equal(a["torch_rng"], b["torch_rng"]) and a["fingerprint"] == b["fingerprint"]
    checks.append(("checkpoint: the same weights, RNG state and data fingerprint", same))
    for metrics in ("train_metrics.json", "evaluation_metrics.json"):
        a, b = _json(new / REPORTS / metrics), _json(old / REPORTS / metrics)
        shared = [k for k in b if "per_s" not in k and "wall_s" not in k]
        checks.append((f"{metrics}: every earlier non-timing metric equal ({len(a) - len(b)} new)",
                       all(a[k] == b[k] for k in shared)))  # fmt: skip
    return checks


def main(argv: list[str]) -> int:
    new, old = Path(argv[0]), Path(argv[1])
    checks = explain(new, old)
    for line, same in checks:
        print(f"{'same   ' if same else 'DIFFERS'} {line}")
    return 0 if all(same for _, same in checks) else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
