"""Validated, frozen settings (layer 0).

Every settings class derives from :class:`Settings`: unknown keys are rejected with a
"did you mean", values are validated, instances are immutable. Load them with
:func:`load_settings` (from a mapping) or :func:`load_toml` (from a file); either raises
:class:`slamnav.errors.ConfigError` naming the file and the dotted key.
"""

from .base import Settings, load_settings, load_toml, to_toml_dict

__all__ = ["Settings", "load_settings", "load_toml", "to_toml_dict"]
