"""entry-gym: a validated capsule deboost-plus-entry simulator as a Gymnasium environment.

``import entry_gym`` registers ``EntryGuidance-v0`` (the env module itself loads lazily, on
``gymnasium.make``).
"""

__version__ = "0.1.0"


def _register() -> None:
    import gymnasium

    if "EntryGuidance-v0" not in gymnasium.registry:
        gymnasium.register(
            id="EntryGuidance-v0",
            entry_point="entry_gym.envs.entry_guidance:EntryGuidanceEnv",
        )


_register()
