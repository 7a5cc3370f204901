"""Test environment: no network for Drake, a non-interactive matplotlib backend."""
import os

os.environ["DRAKE_ALLOW_NETWORK"] = "none"
os.environ["MPLBACKEND"] = "Agg"


def pytest_collection_modifyitems(config, items):
    """Run the ``slow`` tests first. With ``-n auto`` xdist hands tests out in collection order, so
    a three-minute test collected last runs alone at the end while the other worker idles; longest
    first is the classic schedule that bounds that tail. The order is deterministic (a stable sort of
    the collection), so every worker agrees on it, and no test may depend on it."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
