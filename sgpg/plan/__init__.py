"""Planning end to end (planner), its size limits (limits), the files the plan stage writes (output) and its pictures (geometry_arrays, viz)."""
