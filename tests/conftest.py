"""Shared fixtures: composing the project's config without running Hydra's app."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from omegaconf import DictConfig

from kgad.pipeline.config import Config, compose_dict, typed


@pytest.fixture
def compose_cfg() -> Iterator[Callable[..., DictConfig]]:
    """compose_cfg(*overrides) -> the composed root config."""
    yield compose_dict


@pytest.fixture
def typed_cfg(compose_cfg) -> Callable[..., Config]:
    """typed_cfg(*overrides) -> the composed config, typed as kgad.run types it (kgad.pipeline.config.typed)."""
    return lambda *overrides: typed(compose_cfg(*overrides))
