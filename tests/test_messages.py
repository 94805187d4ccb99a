"""Message schemas: round trip, and every kind of malformed payload is rejected."""

import math

import msgpack
import pytest

from mermaid_lite import messages
from mermaid_lite.messages import Command, InvalidMessage, Odometry, Pose

POSE = Pose(tick=3, t=0.03, pose=(1.0, -2.0, 0.5), velocity=(0.1, 0.2, 0.3), sigma=(0.01, 0.01, 0.02))


def test_round_trip_is_a_msgpack_map_with_version():
    payload = messages.encode(POSE)
    raw = msgpack.unpackb(payload)
    assert raw["v"] == messages.SCHEMA_VERSION
    assert raw["pose"] == [1.0, -2.0, 0.5]
    assert messages.decode(payload, Pose) == POSE


def _pose_dict(**changes):
    raw = msgpack.unpackb(messages.encode(POSE))
    raw.update(changes)
    return msgpack.packb(raw)


@pytest.mark.parametrize("payload", [
    b"\xc1garbage",                                  # not msgpack
    msgpack.packb([1, 2, 3]),                        # not a map
    _pose_dict(v=2),                                 # unknown schema version
    _pose_dict(pose=[1.0, 2.0]),                     # wrong shape
    _pose_dict(pose=[1.0, 2.0, math.nan]),           # not finite
    _pose_dict(velocity=[1.0, math.inf, 0.0]),       # not finite
    _pose_dict(tick="3"),                            # wrong type
    _pose_dict(tick=-1),                             # out of range
    msgpack.packb({"v": 1, "tick": 1, "t": 0.0}),    # missing fields
])
def test_malformed_payloads_raise_invalid_message(payload):
    with pytest.raises(InvalidMessage):
        messages.decode(payload, Pose)


def test_command_kind_and_priority_are_checked():
    good = Command(tick=1, t=0.0, kind="velocity", value=(1.0, 0.0, 0.0), period_s=0.04,
                   action="a", behaviour="b")
    raw = msgpack.unpackb(messages.encode(good))
    assert messages.decode(msgpack.packb(raw), Command) == good
    for field, value in (("kind", "jerk"), ("priority", "both")):
        with pytest.raises(InvalidMessage):
            messages.decode(msgpack.packb(raw | {field: value}), Command)


def test_variable_length_vectors_are_still_finite_checked():
    raw = {"v": 1, "tick": 0, "t": 0.0, "wheel_angles_rad": [0.0, math.nan, 0.0], "gyro_rad_s": 0.0}
    with pytest.raises(InvalidMessage):
        messages.decode(msgpack.packb(raw), Odometry)
