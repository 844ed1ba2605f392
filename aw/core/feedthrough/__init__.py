"""The direct feedthrough L̃ of the paper's conjecture (Section VII.D): the controller
``ẋc = Ac xc + Bc e + L (up − uc)``, ``uc = Cc xc + Dc e + L̃ (up − uc)``.

Modules: ``loop`` (the Lur'e loop with the D-term, well-posedness of the algebraic loop),
``conditions`` (the robust LMI whose uncertainty channel has a direct term, and its
frequency twin), ``design`` (joint (L, L̃) by (14) and (22) extended; the H2 floor of any
pair), ``analysis`` (κ*, Table I's γ, H2 figures of any pair), ``records`` (the command
line's DESIGN.json and margin output), ``study`` (the chapter's computation). The simulator
takes ``L_tilde`` (``aw.sim.simulate``; the exact solve of the algebraic loop is
``aw.sim.pwl``). Derivations: book appendix, :ref:`ch-appendix-feedthrough`.
"""

from aw.core.feedthrough.loop import (
    FeedthroughLure,
    WellPosedness,
    check_well_posed,
    feedthrough_gain,
    feedthrough_lure,
    well_posedness,
)

__all__ = ["FeedthroughLure", "WellPosedness", "check_well_posed", "feedthrough_gain",
           "feedthrough_lure", "well_posedness"]
