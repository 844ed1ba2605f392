"""The unknown input observer of Section VI (eqs. 24–28) and the loop it closes (Fig. 5)."""

from aw.core.uio.extended import (
    balanced_extended_loop,
    extended_loop,
    extended_loop_margin,
    extended_loop_stable_nominal,
)
from aw.core.uio.observer import UIO, design_uio, extended_plant

__all__ = ["UIO", "balanced_extended_loop", "design_uio", "extended_loop",
           "extended_loop_margin", "extended_loop_stable_nominal", "extended_plant"]
