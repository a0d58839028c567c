"""Micro-benchmarks: one step of the planner or the simulator, timed (`python -m bench.micro.NAME`)."""
