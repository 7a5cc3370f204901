"""Test environment: no network for Drake, a non-interactive matplotlib backend; the suite's
schedule on xdist workers (``make test``: ``pytest -n auto --dist loadgroup --no-loadscope-reorder``)."""
import os

import pytest

os.environ["DRAKE_ALLOW_NETWORK"] = "none"
os.environ["MPLBACKEND"] = "Agg"

#: Fixture scopes whose value is shared by the tests of one module (computed once per worker).
SHARED_SCOPES = ("module", "class", "package")


def shares_a_fixture(item) -> bool:
    """True when ``item`` requests a fixture computed once for its module (a module-, class- or
    package-scoped fixture, e.g. a 30 s simulation or the Sphinx site). Such tests must run on one
    worker: spread over two, each computes the fixture (measured: the docs site built twice, 65 s)."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return False
    for name in item.fixturenames:
        defs = info.name2fixturedefs.get(name)
        if defs and defs[-1].scope in SHARED_SCOPES:
            return True
    return False


def pytest_collection_modifyitems(config, items):
    """Run the ``slow`` tests first, and keep the tests that share a module-scoped fixture together.

    Order: with ``-n auto`` xdist hands tests out in collection order, so a three-minute test
    collected last runs alone at the end while the other worker idles; longest first is the classic
    schedule that bounds that tail. The sort is stable and deterministic, so every worker agrees on
    it, and no test may depend on it.

    Groups: a test that requests a module-scoped fixture gets the ``xdist_group`` of its module, so
    ``--dist loadgroup`` sends those tests to one worker as one unit (placed where the first of them
    is in the order); every other test is a unit of its own, handed out one or two at a time."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
    for item in items:
        if item.get_closest_marker("xdist_group") is None and shares_a_fixture(item):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
