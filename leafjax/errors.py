"""The errors the library raises for input it cannot use.

The command-line layer (:mod:`leafjax.cli`) reports each as one line with exit status 2; the library
itself knows nothing of exit statuses.
"""


class ConfigError(ValueError):
    """A setting (a config field, an argument) that cannot be used; the message names it and says why."""


class DemoError(ValueError):
    """A demonstration file that cannot be used; the message names the file and the field."""


class RunDirError(ValueError):
    """A run directory that does not fit the command: unreadable config.json, or checkpoints whose
    arrays do not match the config (another family or network size)."""
