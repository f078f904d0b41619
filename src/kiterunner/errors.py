"""Errors that carry a message meant for the user: the CLI prints them on one line and exits non-zero."""


class KiterunnerError(Exception):
    """Base class: bad input or an unusable environment, described in one line."""


class ConfigError(KiterunnerError, ValueError):
    """A configuration value is out of range or inconsistent."""


class GeoTiffError(KiterunnerError):
    """A GeoTIFF is missing, lacks a CRS or georeference, or has the wrong bands."""


class DatasetError(KiterunnerError):
    """A dataset folder is missing, malformed, or not ours to write into."""


class RendererUnavailable(KiterunnerError):
    """No OpenGL backend could be opened for MuJoCo rendering."""


class CheckpointError(KiterunnerError):
    """A model checkpoint is missing, corrupt, or made for another configuration."""
