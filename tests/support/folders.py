"""What a folder holds, as the durability tests read it: the store's working
folder (``.staging``, kept beside what it publishes) counts only when it holds
something, which is what a kill could have left."""

from pathlib import Path

from granchain.store import names


def entries(folder: Path, skip=()) -> list[str]:
    """The names in ``folder`` but those in ``skip`` and an empty ``.staging``."""
    return sorted(p.name for p in Path(folder).iterdir()
                  if p.name not in skip and not (p.name == names.WORK and not any(p.iterdir())))
