"""Benchmarks: micro-benchmarks of the planner's and simulator's steps (bench.micro) and end-to-end
experiments (bench.experiments); results in bench/results/. Run each as `python -m bench.micro.NAME`."""
