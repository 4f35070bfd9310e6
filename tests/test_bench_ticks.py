"""The per-tick CPU tool refuses bad input with a usage line before it starts a server."""

from __future__ import annotations

import pytest

from workbench.bench import ticks


@pytest.mark.parametrize("argv, said", [(["x"], "could not convert"), (["0"], "positive"),
                                        (["5", "Nope"], "TAB must be one of Motion, Estimates")])
def test_bad_arguments_get_a_usage_line_and_status_2(argv, said, capsys):
    assert ticks.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: python -m workbench.bench.ticks") and said in err
