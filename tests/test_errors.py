"""mobile_ik.errors: ProblemError.rekeyed, the one way to change an error's key and source, and rekeying."""

from __future__ import annotations

import pytest

from mobile_ik.errors import ProblemError, URDFError, rekeying


def test_rekeyed_changes_the_key_the_prefix_and_the_source_only() -> None:
    error = URDFError("no frame 'tool'", key="tip", value="tool", source="")
    moved = error.rekeyed(under="arm", source="x.toml")
    assert type(moved) is URDFError and (moved.key, moved.value, moved.reason) == (
        "arm.tip",
        "tool",
        error.reason,
    )
    assert str(moved) == "x.toml, key 'arm.tip', value 'tool': no frame 'tool'"
    assert error.key == "tip" and error.source == ""  # the original is unchanged
    assert error.rekeyed("platform").key == "platform"
    assert (
        error.rekeyed(str.upper, under="arm").key == "arm.TIP"
    )  # a function of the old key, then the prefix
    assert ProblemError("bad", source="a.toml").rekeyed(str.upper, under="solver").key == "solver"
    assert moved.rekeyed().source == "x.toml" and moved.rekeyed(source="y.json").source == "y.json"


def test_rekeying_re_raises_every_problem_error_of_a_block() -> None:
    with pytest.raises(ProblemError) as raised, rekeying(under="platform_options"):
        raise ProblemError("must be > 0", key="length", value=0.0)
    assert raised.value.key == "platform_options.length" and raised.value.__cause__ is None
    with pytest.raises(ValueError, match="not a ProblemError"), rekeying(under="x"):
        raise ValueError("not a ProblemError")
