"""bench.py's config overrides (the timing itself needs a GPU and is not a test)."""

from __future__ import annotations

import pytest

import bench
from configs import se


def test_overrides_set_values_and_refuse_unknown_keys_and_wrong_types():
    config = bench.apply_overrides(se.get_config(), ["env.sim.iterations=2", "ppo.num_epochs=3",
                                                      "env.sim.impratio=1"])
    assert config.env.sim.iterations == 2 and config.ppo.num_epochs == 3
    assert config.env.sim.impratio == 1.0 and isinstance(config.env.sim.impratio, float)
    with pytest.raises(ValueError, match="no key 'env.sim.iteration'"):
        bench.apply_overrides(se.get_config(), ["env.sim.iteration=2"])
    with pytest.raises(ValueError, match="env.sim.iterations"):
        bench.apply_overrides(se.get_config(), ["env.sim.iterations=fast"])
    with pytest.raises(ValueError, match="KEY=VALUE"):
        bench.apply_overrides(se.get_config(), ["env.sim.iterations"])
