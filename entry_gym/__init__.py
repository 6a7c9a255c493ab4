"""entry-gym: a validated capsule deboost-plus-entry simulator as a Gymnasium environment."""

__version__ = "0.1.0"
