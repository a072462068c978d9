"""The fast-mode switch read by the library (HOMEO_FAST)."""

import pytest

from homeo import fast
from homeo.errors import HomeoError


@pytest.mark.parametrize(
    "value,expected", [(None, False), ("", False), ("0", False), ("1", True), (" 1 ", True)]
)
def test_fast_reads_the_environment_at_every_call(monkeypatch, value, expected):
    if value is None:
        monkeypatch.delenv("HOMEO_FAST", raising=False)
    else:
        monkeypatch.setenv("HOMEO_FAST", value)
    assert fast.fast() is expected
    assert fast.choose(1200.0, 20.0) == (20.0 if expected else 1200.0)


def test_a_bad_value_is_refused_with_its_name(monkeypatch):
    monkeypatch.setenv("HOMEO_FAST", "yes")
    with pytest.raises(HomeoError, match="HOMEO_FAST: expected 0 or 1, got 'yes'"):
        fast.fast()
