"""The outcome of one check of ``pm2e check``, and a model's report: what every output
(the text summary, JSON, JUnit XML, pytest items) is made from."""
from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import Pm2eError, printable

PASS, FAIL, SKIP = "pass", "fail", "skip"


@dataclass(frozen=True)
class Outcome:
    """The result of one check: a model, a pose (None for the model itself), a check name."""

    model: str
    pose: str | None
    check: str  # "model", "expectation file", one of POSE_CHECKS, or a quantity key such as "K[x,x]"
    status: str  # PASS, FAIL or SKIP
    detail: str  # what was found (PASS), the problem (FAIL) or why it was not checked (SKIP)
    warning: str = ""
    values: dict = field(default_factory=dict)  # expected, actual, tolerance, unit (expectations)
    seconds: float = 0.0

    @property
    def name(self) -> str:
        """``I-a::K[x,x]``, or ``model``: the test name in JUnit XML and pytest."""
        return self.check if self.pose is None else f"{self.pose}::{self.check}"

    @property
    def line(self) -> str:
        """One line naming the model, the pose, the check and the detail (file names in it
        :func:`~pm2e_pin.errors.printable`)."""
        model = printable(self.model)  # a newline in a file name would break the line
        where = model if self.pose is None else f"{model}: pose '{printable(self.pose)}'"
        line = f"{where}: {self.detail}" if self.check == "model" else f"{where}: {self.check}: {self.detail}"
        return printable(line, keep_spaces=True)


@dataclass
class ModelReport:
    model: str
    expectation_file: str | None = None
    outcomes: list = field(default_factory=list)
    written: str | None = None  # the expectation file --update wrote
    kept: list = field(default_factory=list)  # poses whose tables --update kept unchanged (they did not compute)

    @property
    def ok(self) -> bool:
        return all(o.status != FAIL for o in self.outcomes)

    def add(self, *args, **kwargs) -> None:
        self.outcomes.append(Outcome(self.model, *args, **kwargs))


def problem_text(exc: BaseException, model: str, pose: str | None = None) -> str:
    """An error as one line, without the parts the outcome line already names."""
    if not isinstance(exc, Pm2eError):
        return one_line(f"internal error ({type(exc).__name__}: {exc}); please report it")
    parts = [printable(exc.file) if exc.file and model not in exc.file else None,
             None if exc.element == f"pose '{pose}'" else exc.element, exc.problem]
    return one_line(": ".join(p for p in parts if p))


def one_line(text: str) -> str:
    return " ".join(str(text).split())
