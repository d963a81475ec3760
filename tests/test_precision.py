"""`auto` precision: bfloat16 only on a CPU with native bf16, resolved before it is saved."""

from pathlib import Path

import pytest

from cbet_pipeline.encoders.byol import BYOLConfig
from cbet_pipeline.precision import resolve_precision


def test_auto_is_bfloat16_only_where_the_cpu_has_it():
    flags = Path("/proc/cpuinfo").read_text().split() if Path("/proc/cpuinfo").is_file() else []
    native = "avx512_bf16" in flags or "amx_bf16" in flags
    assert resolve_precision("auto") == ("bfloat16" if native else "float32")
    assert resolve_precision("bfloat16") == "bfloat16" and resolve_precision("float32") == "float32"
    with pytest.raises(ValueError, match="precision must be one of"):
        resolve_precision("float16")


def test_a_config_saves_the_precision_it_resolved_to():
    config = BYOLConfig(precision="auto")
    assert config.to_dict()["precision"] == resolve_precision("auto")
    assert BYOLConfig.from_dict(BYOLConfig(precision="bfloat16").to_dict()).precision == "bfloat16"
