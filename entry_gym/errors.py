"""The one exception family of entry-gym (DESIGN.md, "One error path").

Every layer raises one of these for an *expected* failure; ``entry_gym.cli.main`` is the one
place that turns them into a single line on stderr and an exit code:

- :class:`InputError` (exit 2): bad input the user can fix: a config file or key, a case, a
  policy spec, a CLI flag, an output folder that is not allowed. The message names the flag,
  file or key, quotes the value (a short excerpt at most) and says what is allowed.
- :class:`RunError` (exit 1): a failure at run time on valid input: a simulation that diverged,
  a file system error, a torn or corrupt file found while loading.
- ``KeyboardInterrupt`` (exit 130) is not wrapped: every command cleans up and re-raises it.

This module imports nothing from the package, so every layer (``entry_gym.sim`` included) may
import it.
"""

from __future__ import annotations

EXIT_INPUT = 2
EXIT_RUN = 1
EXIT_INTERRUPT = 130


class EntryGymError(Exception):
    """Base of every expected failure; ``exit_code`` is what the CLI returns for it."""

    exit_code = EXIT_RUN


class InputError(EntryGymError, ValueError):
    """Bad input (config, case, policy spec, flag, output folder): exit code 2."""

    exit_code = EXIT_INPUT


class RunError(EntryGymError, RuntimeError):
    """A failure at run time on valid input (simulation, file system, corrupt file): exit 1."""

    exit_code = EXIT_RUN


def excerpt(value: object, limit: int = 80) -> str:
    """``repr(value)`` cut to at most ``limit`` characters, for error messages."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return text[: limit - 5] + "...'" if text[:1] in "'\"" else text[: limit - 3] + "..."


def run_script(name: str, fn, argv=None) -> None:
    """Run a script's ``fn(argv)`` through the package's one error path: an
    :class:`EntryGymError` is one line ``NAME: error: ...`` on stderr and the exit code of its
    class (2 input, 1 run)."""
    import sys

    try:
        fn(argv)
    except EntryGymError as err:
        print(f"{name}: error: {err}", file=sys.stderr)
        raise SystemExit(err.exit_code) from None
