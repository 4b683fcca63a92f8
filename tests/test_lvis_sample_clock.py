"""SampleConfig.clock: 'cpu' makes SCIP's time limit count CPU seconds (timing/clocktype 1)."""
import pytest

from contactmip.errors import InputError
from contactmip.lvis.sample import SampleConfig


def test_cpu_clock_sets_scips_clock_type_and_keeps_other_params():
    assert SampleConfig().settings() == {}
    cfg = SampleConfig(clock="cpu", params=(("limits/nodes", 50),))
    assert cfg.settings() == {"params": {"limits/nodes": 50, "timing/clocktype": 1}}
    assert SampleConfig.from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize("kwargs", [{"clock": "cpu", "backend": "bnb"}, {"clock": "gpu"}])
def test_bad_clock_is_refused(kwargs):
    with pytest.raises(InputError, match="clock"):
        SampleConfig(**kwargs)
