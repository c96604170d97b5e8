"""The few errors the workflow raises, each a subclass of a built-in.

``InputError`` is a bad scene or option, refused before any engine starts.
``EngineError`` carries the engine's own message (for LAMMPS, the text of its
``ERROR:`` line). ``CrossCheckError`` means LAMMPS and the reference integrator
disagree by more than the scene's tolerance, so the run is not a result.
"""


class InputError(ValueError):
    """A scene field or CLI option has a value the workflow cannot use."""

    def __init__(self, option: str, value, allowed: str):
        self.option, self.value, self.allowed = option, value, allowed
        super().__init__(f"{option}: got {value!r}; {allowed}")


class EngineError(RuntimeError):
    """An engine failed; the message is the engine's own."""


class CrossCheckError(RuntimeError):
    """LAMMPS and the reference integrator disagree beyond the tolerance."""
