"""Every case of the adversarial catalogue (tests/reliability/adversarial.py) ends in a clear one-line error
or the right result: no traceback, hang, memory blow-up, silent wrong result, data loss or code execution."""

from __future__ import annotations

import pytest

from tests.reliability.adversarial import CASES, GOOD


@pytest.mark.parametrize("case", CASES, ids=[f"{c.item}-{c.name}" for c in CASES])
def test_case(case, tmp_path):
    outcome = case.run(tmp_path)
    assert outcome in GOOD, f"{case.name} (issue 31 item {case.item}): {outcome}"
