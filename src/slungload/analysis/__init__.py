"""Post-processing of simulation results: CSV/JSON output and the paper's figures."""
