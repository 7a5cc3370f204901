"""Test environment: no network for Drake, a non-interactive matplotlib backend."""
import os

os.environ["DRAKE_ALLOW_NETWORK"] = "none"
os.environ["MPLBACKEND"] = "Agg"
