"""Typed errors shared by the core, the simulation and the adapters."""


class GraspNodesError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(GraspNodesError, ValueError):
    """A parameter, config file or calibration is missing, malformed or out of range."""


class SpecError(GraspNodesError, ValueError):
    """An object/scene spec string or name cannot be understood."""


class CommandError(GraspNodesError, ValueError):
    """A command is NaN/inf, beyond limits, or otherwise not executable."""


class SensorError(GraspNodesError, RuntimeError):
    """A sensor stream is missing, silent or inconsistent."""


class MapError(GraspNodesError, ValueError):
    """A map operation got a bad volume, resolution or file."""


class SkillError(GraspNodesError, RuntimeError):
    """A skill cannot be run (unknown name, bad request, busy)."""


class PathError(GraspNodesError, ValueError):
    """A caller-named file path is malformed or leads outside the directory it must stay in."""
