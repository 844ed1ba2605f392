"""The core: the anti-windup loop and everything computed on it, with no engine bench in it.

``linalg`` (shared linear algebra), ``loop`` (the loop of eq. 9, its Lur'e forms, the
closed-loop assembly), ``channels`` (diagonal SISO channels: actuators, weights), ``lmi``
(the LMI machinery: problems stated once, solved and re-checked in numpy), ``frequency``
(the frequency-domain twins), ``analysis``, ``synthesis`` and ``structured`` (the static AW
gain: margins, designs (14) and (22), D-scales), ``harmonic`` (harmonic balance of the
dead-zone loop), ``uio`` (the unknown input observer) and ``feedthrough`` (the direct term
L̃). Nothing here imports a layer above it (``aw.sim``, ``aw.iqc``, ``aw.bench``, ``aw.io``,
``aw.study``, ``aw.cli``).
"""
