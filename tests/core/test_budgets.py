"""gimbalpin.budgets: an array checked against the memory available before it is made."""

from __future__ import annotations

import pytest

import gimbalpin as gp
from gimbalpin import budgets
from gimbalpin.budgets import check_memory


def test_the_memory_guard_compares_with_what_is_available(monkeypatch):
    monkeypatch.setattr(budgets, "available_memory", lambda: 1 << 30)
    check_memory(1 << 29, "camera.width/height", "the flow")
    with pytest.raises(gp.InvalidInputError, match=r"^camera.width/height: expected a size whose "
                                                   r"arrays fit in the memory available \(1 GiB\)"
                                                   r"; smaller, got the flow, which needs 2 GiB"):
        check_memory(2 << 30, "camera.width/height", "the flow", "smaller")
    monkeypatch.setattr(budgets, "available_memory", lambda: None)
    check_memory(1 << 60, "x", "anything")  # unknown: not refused
    assert budgets.format_bytes(1536) == "1.5 KiB"
