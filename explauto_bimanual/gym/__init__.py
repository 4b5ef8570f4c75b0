"""The torso's tasks as Gymnasium environments (optional extra ``gym``: ``pip install "explauto-bimanual[gym]"``).

Importing this subpackage registers, in Gymnasium's registry:

=========================================  =================  ===========================================
id                                         max_episode_steps  environment
=========================================  =================  ===========================================
``explauto_bimanual/PegInHole-v0``         250                :class:`~.envs.PegInHoleEnv` (``obj=``)
``explauto_bimanual/PullTowardBody-v0``    200                :class:`~.envs.PullTowardBodyEnv` (``obj=``)
``explauto_bimanual/Reach-v0``             40                 :class:`~.envs.ReachEnv`
=========================================  =================  ===========================================

``import explauto_bimanual`` alone registers nothing and never imports Gymnasium. Without importing
anything first, give :func:`gymnasium.make` the module to import before the id (Gymnasium's
``"module:id"`` form)::

    import gymnasium

    env = gymnasium.make("explauto_bimanual.gym:explauto_bimanual/PegInHole-v0", obj="box")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Gymnasium 1.x loads no plugin entry points any more (only 0.26-0.29 read the ``gymnasium.envs``
entry-point group), so the ``"module:id"`` form is the one way that needs no import of ours. The package
declares no such entry point for those older versions either: they would import this package, and with it
explauto (patched by :mod:`explauto_bimanual.compat`), inside every ``import gymnasium`` of every
program (2.3 s more, measured with 0.29.1), and an error in that import would make ``import gymnasium``
itself fail (their loader calls it outside its ``try``). The extra asks for ``gymnasium >= 1.0``, the
version these environments are tested with (they also pass ``check_env`` under 0.29.1).

:class:`~.policies.ScriptedPolicy` is a controller without learning for every task (a baseline and a
test of the tasks; its success rates: ``python -m benchmarks.gym_policies``):
``policy = ScriptedPolicy(env); action = policy(obs)``.
"""

from __future__ import annotations

try:
    from gymnasium.envs.registration import register, registry
except ImportError:  # pragma: no cover - the extra is installed wherever the tests run
    raise ImportError("explauto_bimanual.gym needs Gymnasium: pip install 'explauto-bimanual[gym]' "
                      "(or pip install 'gymnasium>=1.0').") from None

from .envs import ACTION_TYPES, OBSERVATION_TYPES, PegInHoleEnv, PullTowardBodyEnv, ReachEnv, TorsoTaskEnv
from .policies import JointTracking, Policy, ScriptedPolicy

__all__ = [
    "ACTION_TYPES",
    "ENV_IDS",
    "JointTracking",
    "OBSERVATION_TYPES",
    "PegInHoleEnv",
    "Policy",
    "PullTowardBodyEnv",
    "ReachEnv",
    "ScriptedPolicy",
    "TorsoTaskEnv",
    "register_envs",
]

#: id -> (entry point, max_episode_steps). The step budgets are explained in each class's docstring.
ENV_IDS: dict[str, tuple[str, int]] = {
    "explauto_bimanual/PegInHole-v0": ("explauto_bimanual.gym.envs:PegInHoleEnv", 250),
    "explauto_bimanual/PullTowardBody-v0": ("explauto_bimanual.gym.envs:PullTowardBodyEnv", 200),
    "explauto_bimanual/Reach-v0": ("explauto_bimanual.gym.envs:ReachEnv", 40),
}


def register_envs() -> None:
    """Register :data:`ENV_IDS` in Gymnasium's registry (ids already there are left as they are)."""
    for env_id, (entry_point, max_steps) in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps)


register_envs()
