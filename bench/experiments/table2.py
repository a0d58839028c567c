"""The paper's Table 2 (zhlp, sgpg at seven forward-side overlaps), the one copy the experiments read.

Per overlap: the images planned, the reconstructable percent, and precision and recall at 0.1 m in percent
(None where the paper's aerial triangulation failed: 45-45 and 66-8).
"""

from __future__ import annotations

TABLE2 = {"45-45": (66, 64.8, None), "53-53": (76, 94.4, (93.50, 79.54)), "56-56": (79, 96.8, (94.51, 80.53)),
          "60-60": (86, 99.1, (93.76, 81.07)), "66-66": (97, 99.6, (94.33, 81.18)),
          "66-33": (80, 89.0, (92.01, 78.28)), "66-8": (59, 73.7, None)}
OVERLAPS = tuple(TABLE2)
