"""Dribbling diagrams, runners and figures (Haddadin et al., T-RO 2018)."""
