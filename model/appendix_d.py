"""The printed planar 3-section model of thesis Appendix D (Tatlicioglu et al.), term by term.

Thesis (28): ``tau = M(q) qdd + V(q, qd) qd + G(q) + B(q) + E(q)`` in the thesis ordering
``[s1, s2, s3, k1, k2, k3]``; :class:`AppendixDModel` converts to and from the interleaved
``[s1, k1, s2, k2, s3, k3]`` of the rest of the package at its interface (docs/MODEL.md 1). It is
not the default simulator (docs/MODEL.md 4): the print has wrong units, a bending vector that is not
the gradient of any potential, and ``1/k`` factors everywhere. It is kept, clearly labelled, so
that results can be compared with the literature model.

Transcription (every term as printed, equation numbers in the comments):

* ``r1 .. r26`` (50)-(75) and the 21 entries ``K_ab`` (29)-(49), functions of the lengths, the
  curvatures, ``m`` and ``s``. Readings: ``m`` is the arm's total mass and ``s = s1 + s2 + s3``
  its total length (``s`` is used so in (53), ``cos(s k3)`` next to ``cos((s1 + s2) k3)``), so
  ``m/s`` is a mass per length. ``r12`` (61) is defined but used by no entry.
* The ``K_ab`` are the coefficients of the kinetic energy ``T = sum_{a <= b} K_ab qd_a qd_b``
  (the MAPLE output; hence the letter): ``M_aa = 2 K_aa``, ``M_ab = K_ab``. The print's own
  ``V`` fixes this reading: (77) carries ``-dK_s2s2/ds1 sd2``, which is the Lagrangian's
  ``-1/2 dM_22/ds1 sd2`` only if ``M_22 = 2 K_s2s2``, and so on for every diagonal entry; and
  ``K_k3k3 -> (m/s) s3^5/40`` as ``k3 -> 0``, half the uniform-rod value. ``reading="matrix"``
  takes the entries literally as ``M_ab = K_ab`` instead.
* ``V_ij`` (76)-(111) exactly as printed: signed sums of partial derivatives of the printed
  ``K`` entries times rates (:data:`V_PRINTED`, parsed from the thesis text); the partial
  derivatives are taken by complex-step differentiation of the transcribed entries (exact to
  rounding for these analytic expressions).
* Gravity (112)-(117) with ``d`` read as ``s`` (see :func:`gravity_terms`): then ``G`` is the
  gradient of ``V_g = (m g / s) Phi(q)``; ``g`` is a scalar (the print gives no direction).
* Bending (118)-(123) as printed, with the print's ``k_bi`` [N] (it multiplies dimensionless
  squares in the force ``B1``) taken as ``kb_i / s0_i^2`` (our EI over the rest length squared)
  unless given. Extension (124)-(127) as printed: ``E_i = ke_i (s_i - s0_i)``.

Where the print is visibly wrong the comment at the term says so and gives the reading chosen.
Everything divides by the curvatures: the model is not defined at or near ``k = 0``; the
methods raise ``ValueError`` there (``|k_i| < min_curvature``), the integrators flag the row.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from octarm_gym.model.integrator import (
    STATUS_DEGENERATE,
    STATUS_NONFINITE,
    STATUS_OK,
    commit_rows,
    stage_rows,
)
from octarm_gym.model.lagrangian import LagrangianModel
from octarm_gym.model.params import PlanarParams, default_params

THESIS_VARS = ("s1", "s2", "s3", "k1", "k2", "k3")
ENTRIES = ("s1s1", "s1s2", "s1s3", "s1k1", "s1k2", "s1k3", "s2s2", "s2s3", "s2k1", "s2k2",
           "s2k3", "s3s3", "s3k1", "s3k2", "s3k3", "k1k1", "k1k2", "k1k3", "k2k2", "k2k3", "k3k3")
#: thesis index of each interleaved coordinate: ``q_thesis = q_ours[TO_THESIS]``
TO_THESIS = np.array([0, 2, 4, 1, 3, 5])
FROM_THESIS = np.argsort(TO_THESIS)
READINGS = ("kinetic", "matrix")

#: (76)-(111) as printed: ``"<sign><entry>/<variable>*<rate>"`` = sign * dK_entry/d variable * rate
V_PRINTED = {
    "11": "+s1s1/s1*s1 +s1s1/s2*s2 +s1s1/s3*s3 +s1s1/k1*k1",  # (76)
    "12": "+s1s2/s2*s2 -s2s2/s1*s2 +s1s1/s2*s1 +s1s2/s3*s3 +s1s2/k1*k1 +s1s2/k2*k2 -s2k1/s1*k1 "
          "-s2k2/s1*k2",  # (77)
    "13": "+s1s3/s3*s3 -s3s3/s1*s3 +s1s1/s3*s1 +s1s3/s2*s2 -s2s3/s1*s2 +s1s3/k1*k1 +s1s3/k3*k3 "
          "-s3k1/s1*k1 -s3k2/s1*k2",  # (78)
    "14": "+s1k1/k1*k1 -k1k1/s1*k1 +s1s1/k1*s1 +s1k1/s2*s2 +s1k1/s3*s3 +s1k1/k2*k2 +s1k1/k3*k3 "
          "-k1k3/s1*k3",  # (79)
    "15": "+s1k2/k2*k2 -k2k2/s1*k2 +s1k2/s2*s2 +s1k2/s3*s3 +s1k2/k1*k1 +s1k2/k3*k3 -k1k2/s1*k1 "
          "-k2k3/s1*k3",  # (80)
    "16": "+s1k3/k3*k3 -k3k3/s1*k3 +s1k3/s2*s2 +s1k3/s3*s3 +s1k3/k1*k1 -s2k3/s1*s2 -s3k3/s1*s3",  # (81)
    "21": "+s1s2/s1*s1 -s1s1/s2*s1 +s2s2/s1*s2 +s2k1/s1*k1 +s2k2/s1*k2",  # (82)
    "22": "+s2s2/s1*s1 +s2s2/s2*s2 +s2s2/s3*s3 +s2s2/k2*k2",  # (83)
    "23": "+s2s3/s3*s3 -s3s3/s2*s3 +s2s2/s3*s2 +s1s2/s3*s1 +s2s3/s1*s1 -s1s3/s2*s1 +s2s3/k2*k2 "
          "+s2s3/k3*k3 -s3k1/s2*k1 -s3k2/s2*k2 -s3k3/s2*k3",  # (84)
    "24": "+s2k1/k1*k1 -k1k1/s2*k1 +s2k1/s3*s3 +s2k1/k2*k2 +s2k1/k3*k3 +s1s2/k1*s1 -s1k1/s2*s1 "
          "-k1k2/s2*k2",  # (85)
    "25": "+s2k2/k2*k2 -k2k2/s2*k2 +s2s2/k2*s2 +s2k2/s3*s3 +s2k2/k3*k3 +s1s2/k2*s1 -s1k2/s2*s1",  # (86)
    "26": "+s2k3/k3*k3 -k3k3/s2*k3 +s2k3/s1*s1 +s2k3/s3*s3 +s2k3/k2*k2 -s1k3/s2*s1 -k1k3/s2*k1 "
          "-k2k3/s2*k2",  # (87)
    "31": "+s1s3/s1*s1 -s1s1/s3*s1 +s3s3/s1*s3 +s2s3/s1*s2 +s3k1/s1*k1 +s3k2/s1*k2",  # (88)
    "32": "+s2s3/s2*s2 -s2s2/s3*s2 +s3s3/s2*s3 +s1s3/s2*s1 -s1s2/s3*s1 +s3k1/s2*k1 +s3k2/s2*k2 "
          "+s3k3/s2*k3",  # (89)
    "33": "+s3s3/s1*s1 +s3s3/s2*s2 +s3s3/s3*s3 +s3s3/k3*k3",  # (90)
    "34": "+s3k1/k1*k1 -k1k1/s3*k1 +s3k1/k3*k3 +s1s3/k1*s1 -s1k1/s3*s1 -s2k1/s3*s2 -k1k2/s3*k2",  # (91)
    "35": "+s3k2/k2*k2 -k2k2/s3*k2 +s3k2/k3*k3 -s1k2/s3*s1 +s2s3/k2*s2 -s2k2/s3*s2 -k2k3/s3*k3",  # (92)
    "36": "+s3k3/k3*k3 -k3k3/s3*k3 +s3s3/k3*s3 +s3k3/s1*s1 +s1s3/k3*s1 -s1k3/s3*s1 +s2s3/k3*s2 "
          "-s2k3/s3*s2 -k1k3/s3*k1",  # (93)
    "41": "+s1k1/s1*s1 -s1s1/k1*s1 +k1k1/s1*k1 +k1k3/s1*k3",  # (94)
    "42": "+s2k1/s2*s2 +k1k1/s2*k1 -s1s2/k1*s1 +s1k1/s2*s1 +s2k1/s1*s1 +k1k2/s2*k2",  # (95)
    "43": "+s3k1/s3*s3 +k1k1/s3*k1 -s1s3/k1*s1 +s1k1/s3*s1 +s2k1/s3*s2 +s3k1/s1*s1 +s3k1/s2*s2 "
          "+k1k2/s3*k2",  # (96)
    "44": "+k1k1/s1*s1 +k1k1/s2*s2 +k1k1/s3*s3 +k1k1/k1*k1 +k1k1/k2*k2 +k1k1/k3*k3",  # (97)
    "45": "+k1k2/k2*k2 +k1k1/k2*k1 +k1k2/k3*k3 +k1k2/s1*s1 +s1k1/k2*s1 -s1k2/k1*s1 +s2k1/k2*s2",  # (98)
    "46": "+k1k3/k3*k3 +k1k1/k3*k1 +k1k3/s2*s2 +k1k3/s3*s3 +s1k1/k3*s1 -s1k3/k1*s1 +s2k1/k3*s2 "
          "+s3k1/k3*s3",  # (99)
    "51": "+s1k2/s1*s1 +k2k2/s1*k2 +k1k2/s1*k1 +k2k3/s1*k3",  # (100)
    "52": "+s2k2/s2*s2 -s2s2/k2*s2 +k2k2/s2*k2 -s1s2/k2*s1 +s1k2/s2*s1 +s2k2/s1*s1",  # (101)
    "53": "+s3k2/s3*s3 +k2k2/s3*k2 +s1k2/s3*s1 -s2s3/k2*s2 +s2k2/s3*s2 +s3k2/s1*s1 +s3k2/s2*s2 "
          "+k2k3/s3*k3",  # (102)
    "54": "+k1k2/k1*k1 -k1k1/k2*k1 -s1k1/k2*s1 +s1k2/k1*s1 -s2k1/k2*s2 +k1k2/s2*s2 +k1k2/s3*s3",  # (103)
    "55": "+k2k2/s1*s1 +k2k2/s2*s2 +k2k2/s3*s3 +k2k2/k2*k2 +k2k2/k3*k3",  # (104)
    "56": "+k2k3/k3*k3 +k2k2/k3*k2 +k1k2/k3*k1 +k2k3/s2*s2 +s1k2/k3*s1 +s2k2/k3*s2 -s2k3/k2*s2 "
          "+s3k2/k3*s3",  # (105)
    "61": "+s1k3/s1*s1 +k3k3/s1*k3 +s2k3/s1*s2 +s3k3/s1*s3",  # (106)
    "62": "+s2k3/s2*s2 +k3k3/s2*k3 +s1k3/s2*s1 +k1k3/s2*k1 +k2k3/s2*k2",  # (107)
    "63": "+s3k3/s3*s3 -s3s3/k3*s3 +k3k3/s3*k3 -s1s3/k3*s1 +s1k3/s3*s1 -s2s3/k3*s2 +s2k3/s3*s2 "
          "+s3k3/s2*s2 +k1k3/s3*k1",  # (108)
    "64": "+k1k3/k1*k1 -k1k1/k3*k1 -s1k1/k3*s1 +s1k3/k1*s1 -s2k1/k3*s2 -s3k1/k3*s3 +k1k3/s1*s1",  # (109)
    "65": "+k2k3/k2*k2 -k2k2/k3*k2 -k1k2/k3*k1 -s1k2/k3*s1 -s2k2/k3*s2 +s2k3/k2*s2 -s3k2/k3*s3 "
          "+k2k3/s1*s1 +k2k3/s3*s3",  # (110), printed over two lines
    "66": "+k3k3/s1*s1 +k3k3/s2*s2 +k3k3/s3*s3 +k3k3/k3*k3",  # (111)
}


def _v_table() -> np.ndarray:
    """:data:`V_PRINTED` as integer rows ``(i, j, sign, entry, variable, rate)`` (thesis order)."""
    rows = []
    for key, text in V_PRINTED.items():
        i, j = int(key[0]) - 1, int(key[1]) - 1
        for term in text.split():
            sign = 1 if term[0] == "+" else -1
            entry, rest = term[1:].split("/")
            var, rate = rest.split("*")
            rows.append((i, j, sign, ENTRIES.index(entry), THESIS_VARS.index(var),
                         THESIS_VARS.index(rate)))
    return np.array(rows, dtype=np.int64)


V_TABLE = _v_table()
_ENTRY_INDEX = np.array([[ENTRIES.index(a + b) if a + b in ENTRIES else ENTRIES.index(b + a)
                          for b in THESIS_VARS] for a in THESIS_VARS])


# ---------------------------------------------------------------- the printed terms
def r_functions(s1, s2, s3, k1, k2, k3, sin: Callable = np.sin, cos: Callable = np.cos) -> dict:
    """``r1 .. r26`` of (50)-(75); any numeric type (float, complex, mpmath) with ``sin, cos``."""
    s = s1 + s2 + s3
    s12 = s1 + s2
    return {
        1: s1 * cos(s1 * k1) - sin(s1 * k1) / k1,                                      # (50)
        2: s2 * cos(s2 * k2) - sin(s2 * k2) / k2,                                      # (51)
        3: s3 * cos(s3 * k3) - sin(s3 * k3) / k3,                                      # (52)
        4: (cos(s * k3) - cos(s1 * k1 - s * k3)) / (k1 * k3 ** 2),                     # (53)
        5: 1 - cos(s2 * k2),                                                           # (54)
        6: (cos(s12 * k2 - s * k3) - cos(s1 * k2 - s * k3)) / k2,                      # (55)
        7: 1 - cos(s3 * k3),                                                           # (56)
        8: (sin(s1 * k2) - sin(s12 * k2)) / (k1 * k2 ** 2),                            # (57)
        9: (sin(s1 * (k1 - k2)) - sin(s1 * k1 - s12 * k2)) / (k1 * k2 ** 2),           # (58)
        10: (sin(s1 * k1 - s12 * k3) - sin(s1 * k1 - s * k3)) / (k1 * k3 ** 2),        # (59)
        # (60) prints the last term "sin(s1 + s2)(k2 - k3)": a missing bracket; read as
        # sin((s1 + s2)(k2 - k3)), the form of every other argument
        11: (sin(s1 * k2 - s12 * k3) - sin(s1 * k2 - s * k3) + sin(s12 * k2 - s * k3)
             - sin(s12 * (k2 - k3))) / (k2 * k3 ** 2),
        12: (sin(s12 * k3) - sin(s * k3)) / k3 ** 2,                                   # (61), unused
        13: (cos(s1 * k2) - cos(s12 * k2)) / k2 ** 2,                                  # (62)
        14: (cos(s12 * k3) - cos(s * k3)) / k3 ** 2,                                   # (63)
        # (64), (67), (68) add where the neighbouring r's subtract; kept as printed
        15: (cos(s1 * k1 - s12 * k3) + cos(s1 * k1 - s * k3)) / (k1 ** 2 * k3 ** 2),
        16: (sin(s12 * k3) - sin(s * k3)) / (k1 * k3 ** 2),                            # (65)
        17: (cos(s12 * k2 - s1 * k1) - cos(s1 * (k2 - k1))) / (k1 ** 2 * k2 ** 2),     # (66)
        18: (cos(s * k3) + cos(s12 * k3)) / (k1 ** 2 * k3 ** 2),                       # (67)
        19: (sin(s * k3) + sin(s12 * k3)) / k3 ** 2,                                   # (68)
        20: -(s2 + s3) * cos(s1 * k1) + s1 + s2 + s3 - sin(s1 * k1) / k1,              # (69)
        21: -s3 * cos(s2 * k2) + s2 + s3 - sin(s2 * k2) / k2,                          # (70)
        22: s3 - sin(s3 * k3) / k3,                                                    # (71)
        23: s3 / (k1 * k2) * (cos(s12 * k2) - cos(s1 * k1 - s12 * k2)),                # (72)
        24: (s2 + s3) / (k1 * k2) * (cos(s1 * (k1 - k2)) - cos(s1 * k2)),              # (73)
        25: s3 / (k1 * k3) * (cos(s1 * k1 - s12 * k3) - cos(s12 * k3)),                # (74)
        # (75) prints "cos(s1 + s2)(k2 - k3)": the bracket of (60) again; read as cos((s1 + s2)(k2 - k3))
        26: s3 / (k2 * k3) * (cos(s1 * k2 - s12 * k3) - cos(s12 * (k2 - k3))),
    }


def k_entries(s1, s2, s3, k1, k2, k3, m, sin: Callable = np.sin, cos: Callable = np.cos) -> dict:
    """The 21 printed entries ``K_ab`` (29)-(49), keyed as in :data:`ENTRIES`.

    Units as printed (``m/s`` a mass per length, lengths in m, curvatures in 1/m): the
    ``s``-``s`` entries come out in kg m^2 and the ``s``-``k`` entries mostly in kg m^3, where
    a kinetic energy needs kg and kg m^2 (docs/MODEL.md 4); some entries mix terms of different
    units (see ``benchmarks/appendix_d_report.py``). No term is rescaled here."""
    r = r_functions(s1, s2, s3, k1, k2, k3, sin, cos)
    ms = m / (s1 + s2 + s3)
    s12 = s1 + s2
    K = {}
    K["s1s1"] = ms / k1 ** 2 * r[20]                                                   # (29)
    K["s1s2"] = ms * (r[8] + r[9] - r[23] - r[24])                                     # (30)
    K["s1s3"] = ms * (r[16] + r[10] - r[25])                                           # (31)
    K["s1k1"] = ms * (-r[1] / k1 ** 3 - s1 / (k2 * s3) * r[23] - s1 / (k2 * (s2 + s3)) * r[24]
                      - 2 / k1 ** 3 * r[20] - s1 / (k3 * s3) * r[25] - s1 * r[4]
                      + s1 / k1 * ((s3 + s2) / k1 - s2 / k2 - s3 / k3) * sin(s1 * k1))  # (32)
    K["s1k2"] = ms * (-2 / k2 * r[8] - 2 / k2 * r[9] - s2 / (k3 * s3) * r[25] - s2 * r[4]
                      + r[24] / k2 + (s3 - s2) / (k2 * s3) * r[23]
                      - s2 * s3 / k1 * (1 / k3 - 1 / k2) * sin(s1 * k1))               # (33)
    K["s1k3"] = ms * (-2 / k3 * r[16] - 2 / k3 * r[10] + r[25] / k3 - s3 * r[4])      # (34)
    K["s2s2"] = ms / k2 ** 2 * r[21]                                                   # (35)
    K["s2s3"] = ms * (r[26] - r[11])                                                   # (36)
    K["s2k1"] = (ms * (r[24] / k1 + s1 / k2 ** 3 * r[5] + s1 / (k3 * s3) * r[26] - s1 / k2 * r[13])
                 - ms * (k1 * k2 * (s1 * (s1 + s2 + s3) / k1 + 1 / (k1 ** 2 * k2) - s1 * s3 / k3)
                         * r[8] - r[9] / k1)
                 + ms * (s1 / k3 ** 2 * r[6] + s1 / k2 * (s1 / k1 + s2 / k2) * sin(s1 * k2))
                 - ms * (s1 * s12 / (k2 * k1) * sin(s12 * k2)))                        # (37)
    K["s2k2"] = ms * (s2 / (k3 * s3) * r[26] + s2 / k3 ** 2 * r[6] - r[2] / k2 ** 3
                      - 2 / k2 ** 3 * r[21] + s2 * s3 * k1 * k2 * (1 / k3 - 1 / k2) * r[8])  # (38)
    # (39) prints m/(d k3): d is defined nowhere and every other entry has m/s; read m/(s k3)
    K["s2k3"] = ms / k3 * (s3 / k3 * r[6] - r[26] + 2 * r[11])
    K["s3s3"] = ms / k3 ** 2 * r[22]                                                   # (40)
    K["s3k1"] = (ms * (s1 / k3 ** 3 * r[7] - r[10] / k1 - r[16] / k1 + r[25] / k1)
                 + ms * (s1 * (1 / k1 - 1 / k3) * (r[14] - s3 / k3 * sin(s12 * k3))))  # (41)
    K["s3k2"] = (ms * (s2 / k3 ** 3 * r[7] - r[26] / k2 + r[11] / k2)
                 + ms * (s2 * (1 / k2 - 1 / k3) * (r[14] - s3 / k3 * sin(s12 * k3))))  # (42)
    K["s3k3"] = ms / k3 ** 3 * (-r[3] - 2 * r[22])                                     # (43)
    # (44): r1/k1 (a length squared) sits among terms of length^5; kept as printed
    K["k1k1"] = (ms * (s1 / (k1 * k2 * s3) * r[23] + s1 / (k1 * k2 * (s2 + s3)) * r[24]
                       + s1 / (k1 * k3 * s3) * r[25] + s1 / k1 * r[4])
                 + ms * (s1 ** 2 * k1 * (1 / k2 - 1 / k1) * r[8]
                         + s1 ** 2 * k1 * (1 / k3 - 1 / k1) * r[16] + r[1] / k1 + r[20] / k1 ** 4)
                 + ms * (s1 / k1 ** 2 * (s2 / k2 + s3 / k3 - (s2 + s3) / k1) * sin(s1 * k1))
                 + ms * (s1 ** 2 * (s2 / k2 ** 2 - s2 / (k1 * k2) - s3 / (k1 * k3) + s3 / k2 ** 2
                                    + (s3 + s2) / (2 * k1 ** 2) + s1 / (6 * k1 ** 2))))
    K["k1k2"] = (ms * (((s2 + s3) / k1 ** 2 + 2 * s1 / k2 * (1 / k2 - 1 / k1)) * r[13]
                       + s2 / k1 * r[4] + s2 / (k1 * k3 * s3) * r[25])
                 + ms * (2 * s2 / (k1 * k2 * s3) * r[23] + (s2 + s3) * r[17]
                         + s1 * s2 * k1 * (2 / k3 - 1 / k2 - 1 / k1) * r[16] + 2 / (k1 * k2) * r[9])
                 + ms * (k1 * (-s1 * s2 / k2 + s1 * (s3 + s2) / k1 - s1 * s3 / k3
                               + 2 / (k1 ** 2 * k2)) * r[8]
                         - s1 / (k2 * k3 * s3) * r[26] - s1 / (k2 * k3 ** 2) * r[6])
                 + ms * (s1 / k2 ** 4 * cos(s2 * k2)
                         - 2 * s1 * s2 / k2 ** 2 * (1 / k2 - 1 / k1) * sin(s12 * k2))
                 - ms * (s2 * s3 / k1 ** 2 * (1 / k2 - 1 / k3) * sin(s1 * k1) - s1 / k2 ** 4
                         + s1 * s2 ** 2 / (2 * k2 ** 2))
                 - ms * (s1 * s2 * s3 * (1 / (k1 * k3) + 1 / (k2 * k3) - 1 / (k1 * k2)
                                         - 2 / k3 ** 2)))                              # (45)
    K["k1k3"] = ms * (2 / (k1 * k3) * r[10] + s3 * r[18] - s3 * r[15] + 2 / (k1 * k3) * r[16]
                      - s1 / k3 ** 4 * r[7] + s1 * s3 * (1 / k1 - 1 / k3) * r[19]
                      + 2 * s1 / k3 * (1 / k3 - 1 / k1) * r[14]
                      + s1 * s3 ** 2 / (2 * k3 ** 2))                                  # (46)
    K["k2k2"] = ms * (-s2 / (k2 * k3 * s3) * r[26] - s2 / (k2 * k3 ** 2) * r[6]
                      - s2 ** 2 * k1 * (1 / k2 - 1 / k3) * r[16] + r[21] / k2 ** 4 + r[2] / k2 ** 4
                      + s2 * s3 * k1 * (1 / k2 - 1 / k3) * r[8]
                      + s2 ** 2 * (s2 + 3 * s3) / (6 * k2 ** 2)
                      + s3 * s2 ** 2 / k3 * (1 / k3 - 1 / k2))                         # (47)
    K["k2k3"] = ms * (-s2 / k3 ** 4 * r[7] - 2 * s2 / k3 * (1 / k2 - 1 / k3) * r[14]
                      - s3 / (k2 * k3 ** 2) * r[6] + r[26] / (k2 * k3) - 2 / (k2 * k3) * r[11]
                      - s2 * s3 * (1 / k3 - 1 / k2) * r[19]
                      + s2 * s3 ** 2 / (2 * k3 ** 2))                                  # (48)
    K["k3k3"] = ms / k3 ** 2 * (r[3] / k3 ** 2 + s3 ** 3 / 6 + r[22] / k3 ** 2)       # (49)
    return K


def gravity_phi(s1, s2, s3, k1, k2, k3, sin: Callable = np.sin) -> object:
    """``Phi`` with ``G = grad (m g Phi / s)``: the braces that (112)-(114) repeat after
    ``m g / d^2``, ``sum_i [f(S_i k_i) - f(S_{i-1} k_i)] / k_i^2``, ``f(x) = sin x - sin(2x)/2``,
    ``S_i = s1 + .. + s_i``."""
    def f(x):
        return sin(x) - 0.5 * sin(2 * x)
    S1, S2, S3 = s1, s1 + s2, s1 + s2 + s3
    return f(S1 * k1) / k1 ** 2 + (f(S2 * k2) - f(S1 * k2)) / k2 ** 2 + (f(S3 * k3) - f(S2 * k3)) / k3 ** 2


def gravity_terms(s1, s2, s3, k1, k2, k3, m, g, sin: Callable = np.sin, cos: Callable = np.cos
                  ) -> list:
    """``G1 .. G6`` (112)-(117). Every ``d`` in the print (``m g / d``, ``m g / d^2``) is read as
    ``s = s1 + s2 + s3`` (``d`` is defined nowhere; with it, the ``m g / d^2`` braces are the
    derivative of ``1/s`` and ``G`` is the gradient of ``m g Phi / s``, :func:`gravity_phi`)."""
    d = s1 + s2 + s3
    S1, S2, S3 = s1, s1 + s2, s1 + s2 + s3

    def c(x):
        return cos(x) - cos(2 * x)

    def f(x):
        return sin(x) - 0.5 * sin(2 * x)

    phi = gravity_phi(s1, s2, s3, k1, k2, k3, sin)
    tail = m * g / d ** 2 * phi   # the brace repeated in (112)-(114)
    G1 = m * g / d * (c(S1 * k1) / k1 + (c(S2 * k2) - c(S1 * k2)) / k2
                      + (c(S3 * k3) - c(S2 * k3)) / k3) - tail                        # (112)
    # (113) opens "1/k2 [cos((s1+s2) k2) - cos(2(s1+s2) k2)" and never closes the bracket; closed
    # before the k3 bracket, as in (112)
    G2 = m * g / d * (c(S2 * k2) / k2 + (c(S3 * k3) - c(S2 * k3)) / k3) - tail
    G3 = m * g / d * c(S3 * k3) / k3 - tail                                            # (114)
    # (115) prints "+ m g s1/k1^2 [cos(s1 k1) - sin(2 s1 k1)]": no 1/d (the units of the first
    # term need it) and sin where (116), (117) have cos; read m g s1/(d k1^2) [cos - cos(2 .)],
    # the derivative of the first term of Phi, as (116), (117) are of theirs
    G4 = -2 * m * g / (d * k1 ** 3) * f(S1 * k1) + m * g * s1 / (d * k1 ** 2) * c(S1 * k1)
    G5 = (-2 * m * g / (d * k2 ** 3) * (f(S2 * k2) - f(S1 * k2))
          + m * g / (d * k2 ** 2) * (S2 * c(S2 * k2) - S1 * c(S1 * k2)))              # (116)
    G6 = (-2 * m * g / (d * k3 ** 3) * (f(S3 * k3) - f(S2 * k3))
          + m * g / (d * k3 ** 2) * (S3 * c(S3 * k3) - S2 * c(S2 * k3)))              # (117)
    return [G1, G2, G3, G4, G5, G6]


def bending_terms(s1, s2, s3, k1, k2, k3, kb) -> list:
    """``B1 .. B6`` (118)-(123) as printed (not the gradient of any potential, and
    ``B1 = kb1 pi^2/2 + ...`` at zero curvature, docs/MODEL.md 4); ``kb`` the print's ``k_bi`` [N]."""
    pi = math.pi
    S1, S2, S3 = s1, s1 + s2, s1 + s2 + s3

    def sq(x):
        return (pi - 0.5 * x) ** 2

    def cub(S, k):
        return -0.5 * pi * S ** 2 + pi * S ** 3 * k / 6

    B1 = (0.5 * kb[0] * sq(S1 * k1) + 0.5 * kb[1] * (sq(S2 * k2) - sq(S1 * k2))
          + 0.5 * kb[2] * (sq(S3 * k3) - sq(S2 * k3)))                                  # (118)
    B2 = 0.5 * kb[1] * sq(S2 * k2) + 0.5 * kb[2] * (sq(S3 * k3) - sq(S2 * k3))          # (119)
    B3 = 0.5 * kb[2] * sq(S3 * k3)                                                      # (120)
    B4 = 0.5 * kb[0] * cub(S1, k1)                                                      # (121)
    B5 = 0.5 * kb[1] * (cub(S2, k2) - cub(S1, k2))                                      # (122)
    B6 = 0.5 * kb[2] * (cub(S3, k3) - cub(S2, k3))                                      # (123)
    return [B1, B2, B3, B4, B5, B6]


# ---------------------------------------------------------------- the model
class AppendixDModel(LagrangianModel):
    """The thesis's printed planar 3-section model (Appendix D) with the interface of
    :class:`~octarm_gym.model.dynamics.PlanarPCC` (``q = [s1, k1, s2, k2, s3, k3]``).

    Args:
        params: a 3-section parameter set (default ``configs/model/octarm.yaml``); the model
            uses the total mass (the print has one ``m``), ``ke``, ``s0``, ``kb`` and damping.
        g: the print's scalar gravity [m/s^2] (default ``|params.gravity|``: 0 on the table).
        bending_stiffness: the print's ``k_b1..3`` [N] (default ``kb / s0^2``).
        reading: ``"kinetic"`` (default; ``M_aa = 2 K_aa``, ``M_ab = K_ab``) or ``"matrix"``
            (``M_ab = K_ab``), see the module docstring.
        min_curvature: ``|k_i|`` below this [1/m] is "near k = 0": the methods raise
            ``ValueError``, the integrators flag the row ``STATUS_DEGENERATE``. In double
            precision the printed entries lose accuracy to cancellation like ``(k s)^-4``:
            ~1e-12 relative at ``|k| ~ 1``, ~2e-9 at 0.1, ~2e-6 at 0.02, 0.4 at 0.001 (against
            50-digit arithmetic, ``tests/test_appendix_d.py``).
        require_pd: as :class:`PlanarPCC`, accelerations are NaN (the integrators flag
            ``STATUS_DEGENERATE``) where ``M`` is not positive definite. The printed ``M`` is
            indefinite at many states (``benchmarks/appendix_d_report.py``); ``False`` solves
            with any non-singular ``M`` so that its motion can be studied at all.
    """

    def __init__(self, params: PlanarParams | None = None, g: float | None = None,
                 bending_stiffness: np.ndarray | None = None, reading: str = "kinetic",
                 min_curvature: float = 0.1, require_pd: bool = True) -> None:
        self.params = params if params is not None else default_params()
        p = self.params
        if p.n_sections != 3:
            raise ValueError(f"the Appendix D model has 3 sections, got {p.n_sections}")
        if reading not in READINGS:
            raise ValueError(f"reading must be one of {list(READINGS)}, got {reading!r}")
        self.reading = reading
        self.mass = float(np.sum(p.mass))
        self.g = float(np.linalg.norm(p.gravity)) if g is None else float(g)
        kb = p.kb / p.s0 ** 2 if bending_stiffness is None else np.asarray(bending_stiffness, float)
        if kb.shape != (3,) or not np.all(np.isfinite(kb)):
            raise ValueError(f"bending_stiffness must be 3 finite numbers, got {bending_stiffness!r}")
        self.bending_stiffness = kb
        if not (min_curvature > 0 and np.isfinite(min_curvature)):
            raise ValueError(f"min_curvature must be a positive number, got {min_curvature!r}")
        self.min_curvature = float(min_curvature)
        self.require_pd = bool(require_pd)
        self._damping = np.ascontiguousarray(p.damping)
        self.n_dof = 6

    def __repr__(self) -> str:
        return (f"AppendixDModel(reading={self.reading!r}, min_curvature={self.min_curvature}, "
                f"require_pd={self.require_pd})")

    # ------------------------------------------------------------------ validity
    def defined(self, q: np.ndarray) -> np.ndarray:
        """Where the printed terms are defined: every ``|k_i| >= min_curvature`` and every
        ``s_i > 0``, ``(...)`` bool."""
        q = np.asarray(q, dtype=float)
        return (np.all(np.abs(q[..., 1::2]) >= self.min_curvature, axis=-1)
                & np.all(q[..., 0::2] > 0, axis=-1) & np.all(np.isfinite(q), axis=-1))

    def _require_defined(self, Q: np.ndarray) -> None:
        bad = ~self.defined(Q)
        if np.any(bad):
            row = Q[int(np.argmax(bad))]
            raise ValueError(
                "the Appendix D model is not defined at or near k = 0 (every |k_i| must be >= "
                f"min_curvature = {self.min_curvature} 1/m, every s_i > 0); got q = {row.tolist()}")

    # ------------------------------------------------------------------ printed terms, batched
    def k_and_gradient(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The 21 entries ``K (..., 21)`` (order :data:`ENTRIES`) and their partial
        derivatives ``dK (..., 21, 6)`` with respect to the thesis variables
        ``[s1, s2, s3, k1, k2, k3]``, by complex-step differentiation (step ``1e-30``)."""
        qt = np.asarray(q, dtype=float)[..., TO_THESIS]
        h = 1e-30
        z = qt[..., None, :] + 1j * h * np.eye(6)            # (..., 6 directions, 6 vars)
        K = k_entries(*np.moveaxis(z, -1, 0), self.mass)
        stacked = np.stack([K[e] for e in ENTRIES], axis=-2)  # (..., 21, 6 directions)
        return stacked[..., 0].real, stacked.imag / h

    def _matrix(self, K: np.ndarray) -> np.ndarray:
        """Thesis-ordered ``M (..., 6, 6)`` from the entries, per :attr:`reading`."""
        M = K[..., _ENTRY_INDEX]
        if self.reading == "kinetic":
            M = M + M * np.eye(6)
        return M

    def _thesis_terms(self, Qt: np.ndarray, QDt: np.ndarray) -> dict[str, np.ndarray]:
        K, dK = self.k_and_gradient(Qt[..., FROM_THESIS])
        i, j, sign, e, v, r = V_TABLE.T
        V = np.zeros(Qt.shape[:-1] + (6, 6))
        np.add.at(V, (slice(None), i, j), sign * dK[:, e, v] * QDt[:, r])
        args = [Qt[..., c] for c in range(6)]
        G = np.stack(gravity_terms(*args, self.mass, self.g), axis=-1)
        Bf = np.stack(bending_terms(*args, self.bending_stiffness), axis=-1)
        E = np.zeros_like(Qt)
        E[..., :3] = self.params.ke * (Qt[..., :3] - self.params.s0)                     # (124)-(127)
        return {"M": self._matrix(K), "V": V, "G": G, "B": Bf, "E": E}

    def _compute(self, Q: np.ndarray, QD: np.ndarray, want_c: bool) -> dict[str, np.ndarray]:
        self._require_defined(Q)
        t = self._thesis_terms(Q[:, TO_THESIS], QD[:, TO_THESIS])
        back = np.ix_(np.arange(Q.shape[0]), FROM_THESIS, FROM_THESIS)
        M, V = t["M"][back], t["V"][back]
        G, Bf, E = (t[k][:, FROM_THESIS] for k in ("G", "B", "E"))
        h = np.einsum("bij,bj->bi", V, QD) + G + Bf + E + QD * self._damping
        s = Q[:, 0::2].sum(axis=1)
        Vg = self.mass * self.g * gravity_phi(*(Q[:, c] for c in (0, 2, 4, 1, 3, 5))) / s
        Ve = 0.5 * np.sum(self.params.ke * (Q[:, 0::2] - self.params.s0) ** 2, axis=1)
        out = {"M": M, "h": h, "G": G, "B": Bf, "E": E, "V_gravity": Vg, "V_elastic": Ve}
        if want_c:
            out["C"] = V
        return out

    def potential_energy(self, q: np.ndarray) -> np.ndarray:
        """``m g Phi / s`` (the potential of (112)-(117)) plus the extension energy
        ``1/2 ke (s - s0)^2`` of (124)-(126), ``(...)``. The printed bending terms have no
        potential (they are not a gradient), so they are not in it."""
        return super().potential_energy(q)

    # ------------------------------------------------------------------ diagnostics
    def mass_matrix_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``dM/dt = sum_j dM/dq_j qd_j`` of the printed entries, ``(..., 6, 6)`` (ours)."""
        q, qd = np.broadcast_arrays(np.asarray(q, float), np.asarray(qd, float))
        self._require_defined(q.reshape(-1, 6))
        _, dK = self.k_and_gradient(q)
        dM = self._matrix(np.moveaxis(dK, -1, -2))       # (..., thesis var, thesis, thesis)
        Mdot = np.einsum("...jab,...j->...ab", dM, qd[..., TO_THESIS])
        return Mdot[..., FROM_THESIS, :][..., FROM_THESIS]

    def lagrangian_coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The centripetal-Coriolis vector the printed ``M`` implies by Lagrange's equations,
        ``Mdot qd - 1/2 d(qd^T M qd)/dq`` ``(..., 6)`` (ours): what ``V qd`` should be."""
        q, qd = np.broadcast_arrays(np.asarray(q, float), np.asarray(qd, float))
        self._require_defined(q.reshape(-1, 6))
        _, dK = self.k_and_gradient(q)
        dM = self._matrix(np.moveaxis(dK, -1, -2))       # (..., thesis var, thesis, thesis)
        qdt = qd[..., TO_THESIS]
        c = (np.einsum("...jab,...j,...b->...a", dM, qdt, qdt)
             - 0.5 * np.einsum("...jab,...a,...b->...j", dM, qdt, qdt))
        return c[..., FROM_THESIS]

    # ------------------------------------------------------------------ dynamics kernels
    def _forward(self, Q: np.ndarray, QD: np.ndarray, TAU: np.ndarray) -> np.ndarray:
        t = self._compute(Q, QD, False)
        return _solve(t["M"], TAU - t["h"], self.require_pd)

    def _integrate(self, Q, QD, TAU, L, APP, dt, n_steps, method, status) -> None:
        """The stages and the status rule of :mod:`octarm_gym.model.integrator`, driven over
        the live rows with the (numpy) accelerations of :meth:`_accel`; a NaN acceleration
        (undefined, or ``M`` not PD / singular) is a degenerate state. No section loads."""
        status[~(np.isfinite(Q).all(axis=1) & np.isfinite(QD).all(axis=1)
                 & np.isfinite(TAU).all(axis=1))] = STATUS_NONFINITE
        for _ in range(n_steps):
            status[(status == STATUS_OK) & ~self.defined(Q)] = STATUS_DEGENERATE
            rows = np.flatnonzero(status == STATUS_OK)
            if rows.size == 0:
                return
            q, v, tau = Q[rows], QD[rows], TAU[rows]
            qt, vt, sq, sv = q.copy(), v.copy(), np.zeros_like(q), np.zeros_like(q)
            ok = np.ones(rows.size, dtype=bool)
            for stage in range(4 if method == 0 else 1):
                a = self._accel(qt, vt, tau)
                ok &= ~np.isnan(a).any(axis=1)
                stage_rows(stage, method, dt, q, v, a, qt, vt, sq, sv)
            codes = np.empty(rows.size, dtype=np.int64)
            commit_rows(q, v, qt, vt, ok, codes)
            status[rows], Q[rows], QD[rows] = codes, q, v

    def _accel(self, Q: np.ndarray, QD: np.ndarray, TAU: np.ndarray) -> np.ndarray:
        """Accelerations for the integrator; NaN rows where undefined or not PD."""
        out = np.full_like(Q, np.nan)
        ok = self.defined(Q)
        if np.any(ok):
            out[ok] = self._forward(Q[ok], QD[ok], TAU[ok])
        return out


def _solve(M: np.ndarray, rhs: np.ndarray, require_pd: bool) -> np.ndarray:
    """``M^-1 rhs`` per row, by Cholesky if ``require_pd`` (NaN rows where ``M`` is not
    positive definite), else by LU (NaN rows where ``M`` is singular)."""
    out = np.full_like(rhs, np.nan)
    for b in range(M.shape[0]):
        try:
            if require_pd:
                L = np.linalg.cholesky(M[b])
                out[b] = np.linalg.solve(L.T, np.linalg.solve(L, rhs[b]))
            else:
                out[b] = np.linalg.solve(M[b], rhs[b])
        except np.linalg.LinAlgError:
            continue
    return out
