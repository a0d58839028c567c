"""Many runs: sweeps (sweep), their Pareto fronts (pareto) and the regression gate (regress)."""
