"""ros.msgs.covariance: the full 21×21 covariance, on hand-built and on arbitrary messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from imu_ipp_ros.core.errors import InputError, NonFiniteError
from imu_ipp_ros.ros import msgs

from .support import FLOATS, SMALL, converts_or_raises_ours, spd, wire


def test_full_covariance_layout_and_validation() -> None:
    """The 21×21 covariance is row-major with dims rows/cols and strides 441/21 and round trips
    exactly; a wrong layout, length or NaN is rejected."""
    rng = np.random.default_rng(8)
    P = spd(rng, 21)
    msg = wire(msgs.covariance_to_msg(P))
    dims = [(d.label, d.size, d.stride) for d in msg.layout.dim]  # type: ignore[attr-defined]
    assert dims == [("rows", 21, 441), ("cols", 21, 21)]
    assert msg.data[1] == P[0, 1] and msg.data[21] == P[1, 0]  # type: ignore[attr-defined]
    np.testing.assert_array_equal(msgs.covariance_from_msg(msg), 0.5 * (P + P.T))  # type: ignore[arg-type]
    wrong = Float64MultiArray(data=P.ravel().tolist())
    wrong.layout.dim = [
        MultiArrayDimension(label="cols", size=21, stride=441),
        MultiArrayDimension(label="rows", size=21, stride=21),
    ]
    with pytest.raises(InputError, match=r"covariance layout\.dim"):
        msgs.covariance_from_msg(wrong)
    short = msgs.covariance_to_msg(P)
    short.data = short.data[:-1]
    with pytest.raises(InputError, match="covariance has 440 values after offset 0, expected 441"):
        msgs.covariance_from_msg(short)
    nan = msgs.covariance_to_msg(P)
    nan.data[5] = math.nan
    with pytest.raises(NonFiniteError, match="covariance contains NaN"):
        msgs.covariance_from_msg(nan)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.sampled_from(["rows", "cols", "x"]), SMALL, st.integers(0, 500))),
    st.integers(0, 5),
    st.lists(FLOATS, max_size=450),
)
def test_full_covariances(dims: list[tuple[str, int, int]], offset: int, data: list[float]) -> None:
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=a, size=b, stride=c) for a, b, c in dims]
    msg.layout.data_offset = offset
    converts_or_raises_ours(msgs.covariance_from_msg, msg)
