"""What each foam kind can do: one table the scene's checks, the effect registry and the
critical search read, instead of lists of kinds scattered over them.

A kind's builder (:mod:`evolver_wrap.builders`) knows its shape; this table says what the
engine may ask of it: whether its films can shrink away between two junctions (T1s), whether
it can hold an obstacle, whether it has a detachment test (the lens: its topology carries the
test, :class:`~evolver_wrap.topology.LensTest`), and which steady-state rule suits it.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class KindAbilities:
    """What a foam kind can do."""

    #: films between two junctions can shrink away: T1s are rendered for it when driven
    #: and dry ("always"), only when it goes on past its detachment ("on_continue": the
    #: lens, whose spanning film then leaves it by a wall T1), or never (no junctions)
    rearranges: str = "always"
    obstacle: bool = False  #: a fixed obstacle can be placed in it
    detaches: bool = False  #: its steady branch ends at a detachment (a stop test)
    steady_rule: str = "window"  #: what numerics.steady_rule = "auto" resolves to

    def can_rearrange(self, on_detach: str) -> bool:
        return self.rearranges == "always" or (self.rearranges == "on_continue"
                                               and on_detach == "continue")


KINDS: dict[str, KindAbilities] = {
    "lens": KindAbilities(rearranges="on_continue", detaches=True, steady_rule="extrapolated"),
    "bamboo": KindAbilities(rearranges="never"),
    "staircase": KindAbilities(),
    "polygons": KindAbilities(obstacle=True),
    "random": KindAbilities(obstacle=True),
    "hexagonal": KindAbilities(),
}


def abilities(kind: str) -> KindAbilities:
    return KINDS[kind]


def kinds_that(ability: str) -> tuple[str, ...]:
    """The kinds with ``ability`` ("obstacle", "detaches") or that always rearrange
    ("rearranges")."""
    if ability == "rearranges":
        return tuple(k for k, a in KINDS.items() if a.rearranges == "always")
    return tuple(k for k, a in KINDS.items() if getattr(a, ability))
