"""``ctc excite`` asked for more harmonics than memory holds (issue 21, item 15): refused with the numbers.

Today ``--harmonics 1000000`` asks NumPy for 146 TiB (the (20 H, H) sine table of the grid) and ends in a
``MemoryError`` traceback; the estimate of :func:`~ctc.identification.excitation.excitation_bytes` is
checked against the memory budget before anything is built.
"""

from __future__ import annotations

import pytest

from ctc.budget import memory_budget
from ctc.cli import main
from ctc.exceptions import InvalidConfig


def test_a_million_harmonics_are_refused_with_the_memory_they_need(capsys, tmp_path):
    """`ctc excite --harmonics 1000000`: exit 2, one line naming harmonics, GiB needed, the budget; no folder."""
    out = tmp_path / "ex"
    code = main(["excite", "--out", str(out), "--harmonics", "1000000", "--no-figures", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert "config 'harmonics': 1000000 harmonics for 2 joints need about" in err
    assert "GiB" in err and "memory budget" in err and "take at most" in err
    assert not out.exists()


def test_the_harmonics_that_fit_are_accepted_and_one_more_is_not(two_link):
    """The count the message offers passes the check; the check refuses the library call before any array."""
    from ctc.identification.excitation import excitation, excitation_bytes

    with pytest.raises(InvalidConfig, match="take at most") as err:
        excitation(two_link, harmonics=1_000_000, verify=False)
    fit = int(str(err.value).split("take at most ")[1].split()[0])
    assert excitation_bytes(fit, two_link.nv) <= memory_budget() < excitation_bytes(fit + 1, two_link.nv)
    assert excitation_bytes(5, two_link.nv) < 2**20  # the default: well under a MiB
