"""Shared fixtures: composing the project's config without running Hydra's app."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig

from kgad.pipeline.config import CONF_DIR, Config, register_configs, typed


@pytest.fixture
def compose_cfg() -> Iterator[Callable[..., DictConfig]]:
    """compose_cfg(*overrides) -> the composed root config."""
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        yield lambda *overrides: compose(config_name="config", overrides=list(overrides))
    GlobalHydra.instance().clear()


@pytest.fixture
def typed_cfg(compose_cfg) -> Callable[..., Config]:
    """typed_cfg(*overrides) -> the composed config, typed as kgad.run types it (kgad.pipeline.config.typed)."""
    return lambda *overrides: typed(compose_cfg(*overrides))
