"""Every stiff and extreme case of the report (unified/stability.py) with the outcome the
report states: each case function returns ok=True when its stated outcome held."""
import pytest

from unified import stability


@pytest.mark.parametrize("case", stability.CASES, ids=lambda c: c.__name__)
def test_stability_case_has_its_stated_outcome(case):
    result = case(quick=True)
    assert result["ok"], result
