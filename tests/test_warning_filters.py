"""``edsr.warning_filters.ignoring``: blocks that threads enter and leave in any order leave the
process's warning filters as they found them, and silence only the warning they name."""

from __future__ import annotations

import warnings

import pytest

from edsr.warning_filters import ignoring


def test_overlapping_blocks_left_in_the_other_order_leave_the_filters_as_they_were() -> None:
    # what two threads do: A enters, B enters, A leaves, B leaves (catch_warnings() left
    # "ignore" installed here, and removed it under B while B was still inside)
    before = list(warnings.filters)
    a, b = ignoring(UserWarning, module=__name__), ignoring(UserWarning, module=__name__)
    a.__enter__()
    b.__enter__()
    a.__exit__(None, None, None)
    with warnings.catch_warnings(record=True) as log:   # B still inside: still silenced
        warnings.warn("inside B", UserWarning, stacklevel=1)
    b.__exit__(None, None, None)
    assert log == []
    assert warnings.filters == before
    with pytest.raises(UserWarning, match="after both"):   # the ini's "error" is back
        warnings.warn("after both", UserWarning, stacklevel=1)


def test_only_the_named_warning_is_silenced() -> None:
    with ignoring(UserWarning, message="known noise"):
        warnings.warn("known noise, from anywhere", UserWarning, stacklevel=1)
        with pytest.raises(UserWarning, match="anything else"):
            warnings.warn("anything else", UserWarning, stacklevel=1)
        with pytest.raises(DeprecationWarning):
            warnings.warn("known noise", DeprecationWarning, stacklevel=1)
    with ignoring(UserWarning, module="some.other.module"):
        with pytest.raises(UserWarning):
            warnings.warn("from this module", UserWarning, stacklevel=1)


def test_a_filter_the_caller_had_installed_stays() -> None:
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="mine", category=UserWarning)
        before = list(warnings.filters)
        with ignoring(UserWarning, message="mine"):
            pass
        assert warnings.filters == before


def test_a_bare_category_is_refused() -> None:
    with pytest.raises(ValueError, match="module= or message="):
        with ignoring(UserWarning):
            pass
