"""End-to-end experiments: planners, flights and reconstructions compared (`python -m bench.experiments.NAME`)."""
