"""Every network behind the policy interface, by the architecture name saved with a policy."""

from __future__ import annotations

import torch

from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.gcbc import GCBC, GCBCConfig
from cbet_pipeline.models.gofar import GoFAR, GoFARConfig
from cbet_pipeline.models.gti import GTI, GTIConfig
from cbet_pipeline.models.ibc import IBC, IBCConfig
from cbet_pipeline.models.keypoint_cbet import KeypointCBeT, KeypointCBeTConfig
from cbet_pipeline.models.play_lmp import PlayLMP, PlayLMPConfig
from cbet_pipeline.models.relay import Relay, RelayConfig
from cbet_pipeline.models.wgcsl import WGCSL, WGCSLConfig

# name: (config class, network class)
ARCHITECTURES: dict[str, tuple[type, type]] = {
    "cbet": (CBeTConfig, CBeT),
    "gcbc": (GCBCConfig, GCBC),
    "keypoint_cbet": (KeypointCBeTConfig, KeypointCBeT),
    "wgcsl": (WGCSLConfig, WGCSL),
    "gofar": (GoFARConfig, GoFAR),
    "ibc": (IBCConfig, IBC),
    "gti": (GTIConfig, GTI),
    "relay": (RelayConfig, Relay),
    "play_lmp": (PlayLMPConfig, PlayLMP),
}
BINNED = ("cbet", "keypoint_cbet")  # architectures that predict k-means bins and offsets (need n_bins)
# architectures whose reward compares compact achieved goals (`achieved_goal`, `goal_threshold`)
GOAL_REACHING = ("wgcsl", "gofar")


def architecture_of(model: torch.nn.Module) -> str:
    """The registered name of a network's exact class."""
    for name, (_, net) in ARCHITECTURES.items():
        if type(model) is net:
            return name
    raise ValueError(f"{type(model).__name__} is not a registered architecture ({sorted(ARCHITECTURES)})")
