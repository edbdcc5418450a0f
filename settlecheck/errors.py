"""Error types of settlecheck and the exit codes they map to.

Exit codes (documented in the README and ``settlecheck --help``):

* 0 -- every rule passes (or the threshold meets the target)
* 1 -- a rule fails
* 2 -- usage, project-file or data-file error
* 3 -- internal or numerical error (divergence, unstable time step)
"""

from __future__ import annotations

EXIT_PASS = 0
EXIT_RULE_FAILS = 1
EXIT_INPUT_ERROR = 2
EXIT_NUMERICAL_ERROR = 3


class SettlecheckError(Exception):
    """Base class; ``exit_code`` tells the CLI how to end."""

    exit_code = EXIT_NUMERICAL_ERROR


class InputError(SettlecheckError):
    """A project, data, rule or CSV file is wrong.

    Parameters
    ----------
    file : str
        The file that holds the bad value ("<inline>" if none).
    key : str
        Key path inside the file, e.g. ``fleet[0].speeds_kmh``, or ``line 12`` for CSV.
    message : str
        What is wrong, with the value and the allowed range.
    """

    exit_code = EXIT_INPUT_ERROR

    def __init__(self, file: str, key: str, message: str):
        self.file = str(file)
        self.key = key
        self.message = message
        super().__init__(f"{self.file}: {key}: {message}" if key else f"{self.file}: {message}")


class NumericalError(SettlecheckError):
    """A simulation diverged or a configuration is known to be unstable."""

    exit_code = EXIT_NUMERICAL_ERROR
