"""How well views reconstruct a surface: the heuristic H (heuristic, Eq. 2), the overlap models (overlap, Eq. 4), submodular selection (submodular, Eq. 5)."""
