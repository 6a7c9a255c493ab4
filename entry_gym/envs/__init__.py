"""Gymnasium environments over the simulator (registered by ``import entry_gym``)."""

from entry_gym.envs.entry_guidance import (
    EntryGuidanceEnv,
    EntryGuidanceRangeEnv,
    make_env_config,
)

__all__ = ["EntryGuidanceEnv", "EntryGuidanceRangeEnv", "make_env_config"]
