"""The simulator's version, kept apart from the simulator: the cache keys of the default model
and the demo's flights read it on every command, without importing the simulator (and the
filter design it needs, whose import is most of a short command's start-up)."""

#: Bumped whenever the simulated flights change for the same seed (caches can key on it).
SIM_VERSION = 10
