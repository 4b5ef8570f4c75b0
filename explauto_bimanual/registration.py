"""The one place where this package's classes enter explauto's registries.

Explauto has no entry points: its factories (``Environment.from_configuration``,
``SensorimotorModel.from_configuration``, ``InterestModel.from_configuration``,
``Experiment.from_settings``, ``ExperimentPool``) look names up in three
module-level dicts. ``import explauto_bimanual`` calls :func:`register_all`,
which adds the entries listed in :data:`ENVIRONMENTS`,
:data:`SENSORIMOTOR_MODELS` and :data:`INTEREST_MODELS`. Every class,
configuration and testcase function in them is module-level and picklable, so
registrations also exist in spawn/forkserver children (which import this
package when they unpickle anything from it).

``register_all`` also has explauto's ``Experiment.from_settings`` ask an
environment class whether the settings make sense for it, when the class
defines ``check_explauto_settings(name, config, context_mode)`` (ours refuse a
delta configuration that explauto would reset before every command or wrap
in a second ``ContextEnvironment``; see
``BimanualTorsoEnvironment.check_explauto_settings``).

Third-party code can register its own entries with :func:`register_environment`,
:func:`register_sensorimotor_model` and :func:`register_interest_model`; a name
already registered by *another* class raises :class:`RegistryConflictError`
instead of silently replacing it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = [
    "ENVIRONMENTS",
    "INTEREST_MODELS",
    "SENSORIMOTOR_MODELS",
    "RegistryConflictError",
    "check_settings",
    "register_all",
    "register_environment",
    "register_interest_model",
    "register_sensorimotor_model",
]

#: name -> (module path, class name, configurations attribute, testcases function name)
ENVIRONMENTS: dict[str, tuple[str, str, str, str]] = {
    "bimanual_torso": ("explauto_bimanual.environments.torso_env", "BimanualTorsoEnvironment", "CONFIGURATIONS",
                       "testcases"),
    "mobile_pusher": ("explauto_bimanual.environments.torso_env", "MobilePusherEnvironment",
                      "PUSHER_CONFIGURATIONS", "pusher_testcases"),
}
#: name -> (module path, class name, configurations attribute)
SENSORIMOTOR_MODELS: dict[str, tuple[str, str, str]] = {
    "context_nn": ("explauto_bimanual.sensorimotor_models.context_nn", "ContextNearestNeighbor", "CONFIGURATIONS"),
}
#: name -> (module path, class name, configurations attribute)
INTEREST_MODELS: dict[str, tuple[str, str, str]] = {
    "context_discretized_progress": ("explauto_bimanual.interest_models.context_progress",
                                     "ContextDiscretizedProgress", "CONFIGURATIONS"),
}


class RegistryConflictError(ValueError):
    """A name is already registered in explauto by a different class."""


def _same_class(a: type, b: type) -> bool:
    if a is b:
        return True
    # A reloaded module produces a new class object of the same name.
    return (
        getattr(a, "__module__", None) == getattr(b, "__module__", None)
        and getattr(a, "__qualname__", None) == getattr(b, "__qualname__", None)
    )


def _check_type(value: object, kind: str, name: str, expected: type | tuple[type, ...]) -> None:
    if not isinstance(value, expected):
        raise TypeError(
            "The %r parameter of register_%s must be %s. Got %r instead."
            % (name, kind, expected.__name__ if isinstance(expected, type) else expected, value)
        )


def _register(registry: dict[str, tuple[Any, ...]], registry_name: str, kind: str, name: str, cls: type,
              entry: tuple[Any, ...]) -> None:
    _check_type(name, kind, "name", str)
    if not isinstance(cls, type):
        raise TypeError("The 'cls' parameter of register_%s must be a class. Got %r instead." % (kind, cls))
    existing = registry.get(name)
    if existing is not None and not _same_class(existing[0], cls):
        raise RegistryConflictError(
            "cannot register %s %r as %s.%s: explauto's %s already maps %r to %s.%s. "
            "Choose another name or remove the existing entry first."
            % (
                kind.replace("_", " "),
                name,
                cls.__module__,
                cls.__qualname__,
                registry_name,
                name,
                existing[0].__module__,
                existing[0].__qualname__,
            )
        )
    registry[name] = entry


def register_environment(name: str, cls: type, configurations: dict[str, dict[str, Any]],
                         testcases: Callable[..., Any]) -> None:
    """Register an environment in ``explauto.environment.environments``.

    Parameters
    ----------
    name : str
        Registry name, as used by ``make_settings``.
    cls : type
        A subclass of ``explauto.Environment``.
    configurations : dict of str to dict
        Configuration name -> constructor keyword arguments (``'default'`` required).
    testcases : callable
        ``testcases(config_name, n_samples=...)`` -> array of sensory goals.
    """
    import explauto.environment
    from explauto import Environment

    if not (isinstance(cls, type) and issubclass(cls, Environment)):
        raise TypeError("The 'cls' parameter of register_environment must be an explauto Environment "
                        "subclass. Got %r instead." % (cls,))
    _check_configurations("environment", configurations)
    if not callable(testcases):
        raise TypeError("The 'testcases' parameter of register_environment must be callable. "
                        "Got %r instead." % (testcases,))
    _register(explauto.environment.environments, "explauto.environment.environments", "environment", name, cls,
              (cls, configurations, testcases))


def register_sensorimotor_model(name: str, cls: type, configurations: dict[str, dict[str, Any]]) -> None:
    """Register a model in ``explauto.sensorimotor_model.sensorimotor_models``."""
    import explauto.sensorimotor_model
    from explauto import SensorimotorModel

    if not (isinstance(cls, type) and issubclass(cls, SensorimotorModel)):
        raise TypeError("The 'cls' parameter of register_sensorimotor_model must be an explauto "
                        "SensorimotorModel subclass. Got %r instead." % (cls,))
    _check_configurations("sensorimotor_model", configurations)
    _register(explauto.sensorimotor_model.sensorimotor_models, "explauto.sensorimotor_model.sensorimotor_models",
              "sensorimotor_model", name, cls, (cls, configurations))


def register_interest_model(name: str, cls: type, configurations: dict[str, dict[str, Any]]) -> None:
    """Register a model in ``explauto.interest_model.interest_models``."""
    import explauto.interest_model
    from explauto import InterestModel

    if not (isinstance(cls, type) and issubclass(cls, InterestModel)):
        raise TypeError("The 'cls' parameter of register_interest_model must be an explauto "
                        "InterestModel subclass. Got %r instead." % (cls,))
    _check_configurations("interest_model", configurations)
    _register(explauto.interest_model.interest_models, "explauto.interest_model.interest_models",
              "interest_model", name, cls, (cls, configurations))


def _check_configurations(kind: str, configurations: object) -> None:
    if not isinstance(configurations, dict) or not configurations:
        raise TypeError("The 'configurations' parameter of register_%s must be a non-empty dict of "
                        "configuration name -> keyword arguments. Got %r instead." % (kind, configurations))
    if "default" not in configurations:
        raise ValueError("The 'configurations' parameter of register_%s must contain a 'default' "
                         "configuration. Got keys %r instead." % (kind, sorted(configurations)))
    for key, value in configurations.items():
        if not isinstance(key, str) or not isinstance(value, dict):
            raise TypeError("The 'configurations' parameter of register_%s must map str to dict. "
                            "Got %r: %r." % (kind, key, value))


def _load(module_path: str, attr: str) -> Any:
    return getattr(importlib.import_module(module_path), attr)


def check_settings(settings: Any) -> None:
    """Run the environment class's ``check_explauto_settings`` on explauto settings (no-op for other classes)."""
    import explauto.environment

    entry = explauto.environment.environments.get(settings.environment)
    check = getattr(entry[0], "check_explauto_settings", None) if entry is not None else None
    if check is not None and settings.environment_config in entry[1]:
        check(settings.environment_config, entry[1][settings.environment_config], settings.context_mode)


def _guard_from_settings() -> None:
    """Make ``explauto.Experiment.from_settings`` call :func:`check_settings` first (idempotent)."""
    from explauto.experiment.experiment import Experiment

    original = Experiment.__dict__["from_settings"].__func__
    if getattr(original, "checks_settings", False):
        return

    def from_settings(cls: type, settings: Any) -> Any:
        check_settings(settings)
        return original(cls, settings)

    from_settings.checks_settings = True  # type: ignore[attr-defined]
    from_settings.__doc__ = original.__doc__
    Experiment.from_settings = classmethod(from_settings)


def register_all() -> None:
    """Register every entry of this package (idempotent)."""
    _guard_from_settings()
    for name, (module, cls, confs, tests) in ENVIRONMENTS.items():
        register_environment(name, _load(module, cls), _load(module, confs), _load(module, tests))
    for name, (module, cls, confs) in SENSORIMOTOR_MODELS.items():
        register_sensorimotor_model(name, _load(module, cls), _load(module, confs))
    for name, (module, cls, confs) in INTEREST_MODELS.items():
        register_interest_model(name, _load(module, cls), _load(module, confs))
