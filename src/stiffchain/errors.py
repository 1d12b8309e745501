"""Project exceptions: one clear message that names the argument and the value."""

from __future__ import annotations

__all__ = ["ConvergenceError", "InputError", "ModelFileError", "StiffchainError"]


class StiffchainError(Exception):
    """Base class of every error the project raises on purpose."""


class InputError(StiffchainError, ValueError):
    """Bad user input: the message names the argument, its value and why it is wrong."""

    def __init__(self, argument: str, value: object, why: str) -> None:
        self.argument = argument
        self.value = value
        self.why = why
        super().__init__(f"{argument}: {why}" if value is None else f"{argument}={_short(value)}: {why}")


class ModelFileError(InputError):
    """A model file that cannot be read or holds a bad entry (the key is the argument)."""


class ConvergenceError(StiffchainError, ArithmeticError):
    """A solver that did not reach its tolerance; the message names the point and the residual."""


def _short(value: object, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
