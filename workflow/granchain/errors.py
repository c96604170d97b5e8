"""The few errors the workflow raises, each a subclass of a built-in.

``InputError`` is a bad scene or option, refused before any engine starts.
``StabilityError`` is a run that blew up, caught by the run-time guards.
``EngineError`` carries the engine's own message (for LAMMPS, the text of its
``ERROR:`` line). A run whose cross-check fails is no exception: its record says so
(``record.RunRecord.status``). Advice in messages names fields as
``field=value``, which the CLI writes as ``--field value``.
"""


class InputError(ValueError):
    """A scene field or parameter has a value the workflow cannot use. ``option``
    is the field's name (``v_impulse``); the CLI shows it as its flag."""

    def __init__(self, option: str, value, allowed: str):
        self.option, self.value, self.allowed = option, value, allowed
        super().__init__(f"{option}: got {value!r}; {allowed}")


class EngineError(RuntimeError):
    """An engine failed; the message is the engine's own."""


class StabilityError(EngineError):
    """A run blew up: a value that is not finite, an overlap beyond the contact
    table, or an energy error past the threshold. ``cause`` names which, ``step``
    where it was seen, ``suggested_timestep`` a step to try instead (or
    ``advice`` says what else to change, where the step is not the cause)."""

    def __init__(self, engine: str, cause: str, step: int | None,
                 suggested_timestep: float | None, advice: str | None = None):
        self.engine, self.cause, self.step = engine, cause, step
        self.suggested_timestep = suggested_timestep
        self.advice = advice or f"try timestep={suggested_timestep:.3g}"
        where = "" if step is None else f" at step {step}"
        super().__init__(f"{engine} became unstable{where}: {cause}; {self.advice}")

    def record(self) -> dict:
        return {"kind": "unstable", "engine": self.engine, "cause": self.cause, "step": self.step,
                "suggested_timestep": self.suggested_timestep, "advice": self.advice}


def interrupted(exc: BaseException) -> bool:
    """Whether a Ctrl-C is among the causes of ``exc``: one that lands while an
    extension module initialises (an import made while LAMMPS runs, or the
    lammps module's own) comes out as that import's ImportError, and whatever
    wraps it."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
