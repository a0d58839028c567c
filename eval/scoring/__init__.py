"""The model against the ground truth: the metrics (metrics) and the evaluation stage's work (evaluate)."""
