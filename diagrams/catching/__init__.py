"""Catching diagrams, Monte Carlo runner, examples and figures (Schill and Buss, T-RO 2018)."""
