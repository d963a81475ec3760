import numpy as np
import pytest

from cbet_pipeline.encoders.diagnostic import BlockReadout
from cbet_pipeline.envs.registry import dataset_description
from studies.block_precision import BlockStateObservation

BLOCKPUSH = dataset_description("blockpush")


class _Encoder:
    cameras = ("overhead",)

    def embed(self, camera, frames):
        return frames.reshape(len(frames), -1)[:, :8].astype(np.float32)


def test_block_state_observation_replaces_only_the_blocks_xy():
    rng = np.random.default_rng(0)
    states = rng.normal(size=(200, 16)).astype(np.float32)
    exact = BlockStateObservation("exact", _Encoder(), None, 0.0, 0)
    assert exact.cameras == () and np.array_equal(exact.replace_blocks(states, None), states)

    noisy = BlockStateObservation("noise", _Encoder(), None, 0.01, 0).replace_blocks(states, None)
    blocks = [0, 1, 3, 4]
    others = [i for i in range(16) if i not in blocks]
    assert np.array_equal(noisy[:, others], states[:, others])
    assert np.std(noisy[:, blocks] - states[:, blocks]) == pytest.approx(0.01, rel=0.15)

    embeddings = np.c_[states[:, blocks], rng.normal(size=(200, 4))]
    readout = BlockReadout.fit(embeddings, states, BLOCKPUSH.probe_dims, ridge=1e-6)
    observation = BlockStateObservation("readout", _Encoder(), readout, 0.0, 0)
    assert observation.cameras == ("overhead",)
    frames = np.zeros((200, 2, 2, 3), np.uint8)  # the fake encoder embeds them to zeros
    read = observation.encode({"overhead": frames}, states)
    assert np.allclose(read[:, blocks], readout(np.zeros((200, 8))), atol=1e-5)
    assert np.array_equal(read[:, others], states[:, others])
    assert np.allclose(
        observation.replace_blocks(states, embeddings)[:, blocks], states[:, blocks], atol=1e-4
    )

    with pytest.raises(ValueError, match="unknown mode"):
        BlockStateObservation("pixels", _Encoder(), None, 0.0, 0)
    with pytest.raises(ValueError, match="BlockReadout"):
        BlockStateObservation("readout", _Encoder(), None, 0.0, 0)
