"""Groups the tests for pytest-xdist's `--dist loadgroup` (scripts/test):
each file's tests go to one worker, so that its module fixtures (the
companion's landing flight) run once, unless a test names a group of its
own (the companion's go-around flight, which shares no fixture and would
otherwise queue behind the landing for most of a minute)."""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
