"""Building registered explauto components by name, with this package's seeding."""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import Any

from explauto.environment import environments
from explauto.interest_model import interest_models
from explauto.sensorimotor_model import sensorimotor_models

from .base import ExperimentConfigError

__all__ = ["build_environment", "build_interest_model", "build_sensorimotor_model"]


def _accepts(cls: Any, name: str) -> bool:
    try:
        return name in inspect.signature(cls.__init__).parameters
    except (TypeError, ValueError):  # pragma: no cover
        return False


def _lookup(registry: dict[str, Any], kind: str, name: str, config: str) -> tuple[Any, dict[str, Any]]:
    if name not in registry:
        raise ExperimentConfigError("unknown %s %r; registered: %s" % (kind, name, sorted(registry)))
    entry = registry[name]
    confs = entry[1]
    if config not in confs:
        raise ExperimentConfigError("unknown configuration %r of %s %r; available: %s"
                                    % (config, kind, name, sorted(confs)))
    return entry[0], dict(confs[config])


def build_environment(name: str, config: str, seed: int | None = None, **overrides: Any) -> Any:
    """The registered explauto environment ``name`` in configuration ``config`` (``overrides`` replace its entries)."""
    cls, kwargs = _lookup(environments, "environment", name, config)
    if _accepts(cls, "sensory_bounds"):
        kwargs["sensory_bounds"] = "authors"  # the paper's models learn in the authors' bounds (docs/fidelity.md)
    kwargs.update(overrides)
    if seed is not None and _accepts(cls, "random_state"):
        kwargs["random_state"] = seed
    return cls(**kwargs)


def build_sensorimotor_model(conf: Any, name: str, config: str, seed: int | None = None, **overrides: Any) -> Any:
    """The registered explauto sensorimotor model ``name`` in configuration ``config`` for ``conf``."""
    cls, kwargs = _lookup(sensorimotor_models, "sensorimotor model", name, config)
    kwargs.update(overrides)
    if seed is not None and _accepts(cls, "random_state"):
        kwargs["random_state"] = seed
    return cls(conf, **kwargs)


def build_interest_model(conf: Any, expl_dims: Sequence[int], name: str, config: str, seed: int | None = None,
                         **overrides: Any) -> Any:
    """The registered explauto interest model ``name`` in configuration ``config`` over ``expl_dims``."""
    cls, kwargs = _lookup(interest_models, "interest model", name, config)
    kwargs.update(overrides)
    if seed is not None and _accepts(cls, "random_state"):
        kwargs["random_state"] = seed
    return cls(conf, expl_dims, **kwargs)


def object_configuration(settings: Any, owner: str) -> dict[str, Any]:
    """The ``'bimanual_torso'`` configuration dict of explauto ``settings`` that has an object (for from_settings)."""
    from explauto_bimanual.environments.torso_env import CONFIGURATIONS

    if settings.environment != "bimanual_torso":
        raise ExperimentConfigError("%s needs settings for 'bimanual_torso'" % owner)
    cfg = CONFIGURATIONS.get(settings.environment_config)
    if cfg is None or cfg.get("obj", "none") == "none":
        raise ExperimentConfigError("%s needs a bimanual_torso configuration with an object; got %r"
                                    % (owner, settings.environment_config))
    return cfg
