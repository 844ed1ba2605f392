"""The core: the anti-windup loop and everything computed on it, with no engine bench in it.

``linalg`` (shared linear algebra), ``loop`` (the loop of eq. 9, its Lur'e forms — with the
direct feedthrough L̃ as the parameter ``L_tilde`` — the closed-loop assembly), ``lure`` (the
Lur'e loop type), ``saturation``, ``wellposed`` (the algebraic loop that L̃ closes),
``channels`` (diagonal SISO channels: actuators, weights), ``lmi``
(the LMI machinery: problems stated once, solved and re-checked in numpy), ``frequency``
(the frequency-domain twins), ``analysis``, ``synthesis`` and ``structured`` (the static AW
gain: margins, designs (14) and (22), D-scales), ``harmonic`` (harmonic balance of the
dead-zone loop), ``regional`` (certified regions of attraction) and ``uio`` (the unknown
input observer). The feedthrough L̃ is a parameter of the loop, the analyses and the designs
(``feedthrough=``), not a package of its own. Nothing here imports a layer above it
(``aw.sim``, ``aw.iqc``, ``aw.bench``, ``aw.io``, ``aw.study``, ``aw.cli``).
"""
