"""How much a deck does beyond what the observables need (``Style``)."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Style:
    """How much the deck does beyond what the observables need.

    The default is the tailored deck. The other settings exist to measure what
    each saving is worth (``granchain bench``): ``neighbor_check`` tests every
    step whether the neighbour list must be rebuilt (where no contact can open,
    ``plan.bounds.contacts_stay_closed``, it never must, and the tailored deck builds
    it once per segment); ``thermo_every`` computes
    and prints the energy that often; ``full_dump_every`` dumps every grain,
    all positions and velocities, that often; ``generous_table`` replaces the
    scene's table with one linear table of ``generous_points`` knots, even in r,
    over every overlap the geometry can hold.
    """

    neighbor_check: bool = False
    thermo_every: int = 0
    full_dump_every: int = 0
    generous_table: bool = False
    generous_points: int = 1_000_000


TAILORED = Style()
GENEROUS_INNER = 0.1        # generous table: from r = 0.1 D0' (or half the tailored inner r) to D0'
