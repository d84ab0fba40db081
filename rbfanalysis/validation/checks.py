"""What :func:`rbfanalysis.validate` returns: each claim of the theory held against a simulation
(:class:`Check`) and the whole report (:class:`ValidationResult`), with their JSON forms (the
``validate --json`` contract). No equation of the paper is implemented here."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotation only
    from ..design.results import GainDesign

__all__ = ["Check", "ValidationResult", "FORMS"]

FORMS = ("corrected", "printed", "gradient")
"""What a check tests: the derivation's claims, the paper's as printed, the unbounded law."""


@dataclass(frozen=True)
class Check:
    """One claim: the theory's value, the simulated value, and whether the claim holds.

    Attributes
    ----------
    name : str
        The claim in words.
    theory, simulated : float
        For bounds: the bound and the largest simulated value; for rates: the promised and the
        measured value.
    holds : bool
        Whether the simulation agrees with the claim.
    form : str
        One of :data:`FORMS`.
    note : str
        How the simulated value was obtained.
    runs, violations : int, optional
        For Monte Carlo checks: the number of runs and of runs that violate the claim.
    violation_probability_upper : float, optional
        For Monte Carlo checks: the 95 % Clopper-Pearson upper bound on the probability of a
        violation.
    extra : dict, optional
        Check-specific numbers kept in the JSON beside the contract's (for example the
        tightness ratio, or why a run lies outside the covered set).
    """

    name: str
    theory: float
    simulated: float
    holds: bool
    form: str = "corrected"
    note: str = ""
    runs: int | None = None
    violations: int | None = None
    violation_probability_upper: float | None = None
    extra: dict | None = None

    def to_dict(self) -> dict:
        """JSON-ready (the DESIGN contract: ``name``, ``theory``, ``simulated``, ``holds``).

        Returns
        -------
        dict
            ``name``, ``theory``, ``simulated``, ``holds``, ``form``, ``note``; for Monte Carlo
            checks also ``runs``, ``violations``, ``violation_probability_upper``; and the keys of
            ``extra`` (``coverage``: why a run is outside the covered set; ``ratio``).
        """
        out = {"name": self.name, "theory": self.theory, "simulated": self.simulated,
               "holds": self.holds, "form": self.form, "note": self.note}
        if self.runs is not None:
            out.update(runs=self.runs, violations=self.violations,
                       violation_probability_upper=self.violation_probability_upper)
        if self.extra:
            out.update(self.extra)
        return out

    def __str__(self) -> str:
        mark = "holds" if self.holds else "FAILS"
        extra = ""
        if self.runs is not None:
            extra = f"  [{self.violations} of {self.runs} runs violate"
            if self.violation_probability_upper is not None:
                extra += f"; P(violation) <= {self.violation_probability_upper:.2g} at 95 %"
            extra += "]"
        return (f"{mark:5s} {self.form:9s} theory {self.theory:10.4g}  simulated "
                f"{self.simulated:10.4g}  {self.name}{extra}")


@dataclass(frozen=True, eq=False)
class ValidationResult:
    """All checks; ``passed`` is True when every check of the corrected theory holds.

    Attributes
    ----------
    checks : tuple of Check
        Every check, in the order :func:`validate` runs them.
    design : GainDesign
        The design the checks are of.
    """

    checks: tuple[Check, ...]
    design: GainDesign

    @property
    def passed(self) -> bool:
        """True when every check of the corrected theory holds."""
        return all(c.holds for c in self.checks if c.form == "corrected")

    @property
    def printed_violations(self) -> tuple[str, ...]:
        """Names of the printed-paper claims that the simulation violates."""
        return tuple(c.name for c in self.checks if c.form == "printed" and not c.holds)

    def to_dict(self) -> dict:
        """JSON-ready (the payload of ``rbfanalysis validate``).

        Returns
        -------
        dict
            ``checks`` (:meth:`Check.to_dict` of each), ``passed`` and ``printed_violations``.
        """
        return {"checks": [c.to_dict() for c in self.checks], "passed": self.passed,
                "printed_violations": list(self.printed_violations)}
