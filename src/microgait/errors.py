"""Typed errors of microgait; the CLI turns each into one line and exit code 2."""

from __future__ import annotations


class MicrogaitError(Exception):
    """Root of every error microgait raises on purpose."""


class ConfigError(MicrogaitError):
    """Invalid user input: a config file, a robot spec, a CLI value.

    Args:
        field: dotted path of the offending field (e.g. ``limbs.0.link_lengths_m``).
        message: what is wrong with it, one line.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}" if field else message)


class ModelBuildError(MicrogaitError):
    """A robot spec that validates but cannot be turned into a MuJoCo model."""


class KinematicsError(MicrogaitError):
    """An inverse-kinematics request that has no solution (reported, never clipped)."""


class StudyInterrupted(MicrogaitError):
    """A study stopped by a signal (SIGTERM, SIGINT, SIGHUP) before it finished.

    Every trial that finished before the signal is in the ledger; running the same study
    again runs only the others.

    Args:
        signum: the signal number.
        message: what was saved, one line.
    """

    def __init__(self, signum: int, message: str = "") -> None:
        import signal

        self.signum = int(signum)
        try:
            self.signal_name = signal.Signals(self.signum).name
        except ValueError:
            self.signal_name = f"signal {self.signum}"
        self.message = message
        super().__init__(message or f"interrupted by {self.signal_name}")

    @property
    def exit_code(self) -> int:
        """The shell's status of a process ended by this signal: 128 + its number."""
        return 128 + self.signum
