"""ESP experiments, single-joint examples and figures (Keppler et al., T-RO 2018)."""
