"""Exceptions raised for bad user input.

Every error a user can cause by writing a file or a flag is a :class:`RelopushError` whose message names the
field and the value; the command line prints the message, never a traceback.
"""

from __future__ import annotations


class RelopushError(Exception):
    """Base class of every error caused by user input (files, flags, arguments)."""


class ConfigError(RelopushError, ValueError):
    """A configuration file or mapping is malformed: unknown key, wrong type, bad value."""


class ScenarioError(RelopushError, ValueError):
    """A scenario is malformed or violates the scenario model (DESIGN section 3)."""


class EnvArgumentError(RelopushError, ValueError):
    """An argument of an environment call is malformed: an action, a goal vector, a reward's info."""
