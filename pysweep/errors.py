"""One exception family. Each error carries fields a caller can act on (what value, which rule,
how to fix it) and renders them into its message."""
from __future__ import annotations


class PysweepError(Exception):
    """Base of every error pysweep raises on purpose.

    Attributes:
        message: what went wrong.
        value: the offending value, if any.
        rule: the rule it broke, if any.
        fix: how to fix it, if known.
    """

    def __init__(self, message: str, *, value=None, rule: str | None = None, fix: str | None = None):
        self.message = message
        self.value = value
        self.rule = rule
        self.fix = fix
        super().__init__(self._render())

    def _render(self) -> str:
        parts = [self.message]
        if self.rule:
            parts.append(f"rule: {self.rule}")
        if self.fix:
            parts.append(f"fix: {self.fix}")
        return "\n  ".join(parts)


class ModelicaError(PysweepError):
    """The Modelica source could not be compiled. ``file``, ``line``, ``column`` locate it when the
    front end (or our search for the unknown name) can; ``detail`` is the front end's full report."""

    def __init__(self, message: str, *, file: str | None = None, line: int | None = None,
                 column: int | None = None, detail: str | None = None, fix: str | None = None):
        self.file, self.line, self.column, self.detail = file, line, column, detail
        where = file or ""
        if line:
            where += f":{line}:{column or 1}"
        super().__init__(f"{where}: {message}" if where else message, fix=fix)


class ToolchainError(PysweepError):
    """A tool the build needs is missing or unusable. ``missing`` names it."""

    def __init__(self, message: str, *, missing: str, fix: str | None = None):
        self.missing = missing
        super().__init__(message, value=missing, fix=fix)


class BuildError(PysweepError):
    """Compiling or packing the FMU failed (compiler output in ``detail``)."""

    def __init__(self, message: str, *, detail: str | None = None, fix: str | None = None):
        self.detail = detail
        super().__init__(message + (f"\n{detail}" if detail else ""), fix=fix)


class UnknownNameError(PysweepError, KeyError):
    """A parameter, start value or variable name the model does not have. ``valid`` lists the
    names it does have."""

    def __init__(self, name: str, kind: str, valid: list[str]):
        self.name, self.kind, self.valid = name, kind, list(valid)
        import difflib

        close = difflib.get_close_matches(name, valid, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        super().__init__(
            f"unknown {kind} name {name!r}{hint}",
            value=name,
            rule=f"valid {kind} names: {', '.join(valid)}",
            fix=f"use one of the valid {kind} names",
        )

    def __str__(self) -> str:  # KeyError would quote the message
        return self._render()


class InputError(PysweepError, ValueError):
    """A setting has a value outside its rule (a grid of 0 points, a negative period count...)."""


class RunError(PysweepError):
    """A run of a system failed (its integration diverged or its model refused a step): what every
    time-domain analysis catches, whatever the system is (``pysweep.dynamics``)."""


class FMICallError(RunError):
    """An FMI function returned an error status. ``function`` and ``status`` say which and what."""

    def __init__(self, function: str, status: int, message: str | None = None):
        self.function, self.status = function, status
        super().__init__(message or f"{function} returned status {status}")
