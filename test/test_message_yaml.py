"""Messages to YAML and back (tools/message_yaml.py), as ros2 topic echo and pub need them.

Why: the embedded `ros2 topic` prints and reads messages through these conversions; what it
prints must be the message's content in ros2cli's layout, and what it reads must land in the
fields it names, or be refused with the field's path.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header, Int32, String, UInt8MultiArray

from saip_msgs.msg import SaipState, TorqueCommand
from tools.message_yaml import (
    MessageFieldError,
    message_to_dict,
    message_to_yaml,
    set_message_fields,
)

STAMP = Time(sec=12, nanosec=345_000_000)


def joint_state() -> JointState:
    return JointState(header=Header(stamp=STAMP, frame_id='lwr_base_link'),
                      name=['a1', 'a2', 'e1'], position=[0.5, -1.25, 2.0],
                      velocity=[0.0, 0.1, -0.2], effort=[])


def filled(msg_class: type, rng: np.random.Generator) -> object:
    """An instance of msg_class with every double, double array and string field set from rng
    (the rest at their defaults), to show nothing is lost either way."""
    msg = msg_class()
    for name, kind in msg.get_fields_and_field_types().items():
        current = getattr(msg, name)
        if kind == 'double':
            setattr(msg, name, float(rng.normal()))
        elif kind in {'sequence<double>', 'sequence<string>'}:
            size = int(rng.integers(1, 8))
            setattr(msg, name, rng.normal(size=size).tolist() if kind.endswith('double>')
                    else [f'j{i}' for i in range(size)])
        elif isinstance(current, np.ndarray):
            setattr(msg, name, rng.normal(size=current.shape).tolist())
        elif kind == 'boolean':
            setattr(msg, name, bool(rng.integers(2)))
        elif kind == 'std_msgs/Header':
            setattr(msg, name, Header(stamp=STAMP, frame_id='lwr_base_link'))
    return msg


def test_yaml_is_ros2cli_s_block_layout_of_the_fields_in_msg_order() -> None:
    assert message_to_yaml(Float64(data=1.5)) == 'data: 1.5\n'
    assert message_to_yaml(String(data='')) == "data: ''\n"
    assert message_to_yaml(joint_state()) == (
        'header:\n'
        '  stamp:\n'
        '    sec: 12\n'
        '    nanosec: 345000000\n'
        '  frame_id: lwr_base_link\n'
        'name:\n- a1\n- a2\n- e1\n'
        'position:\n- 0.5\n- -1.25\n- 2.0\n'
        'velocity:\n- 0.0\n- 0.1\n- -0.2\n'
        'effort: []\n'
    )
    assert message_to_yaml(Float64(data=2.0), flow_style=True) == '{data: 2.0}\n'


@pytest.mark.parametrize('msg_class', [JointState, SaipState, TorqueCommand,
                                       PoseWithCovarianceStamped])
def test_yaml_holds_every_field_and_reads_back_into_an_equal_message(msg_class: type) -> None:
    rng = np.random.default_rng(17)
    for _ in range(5):
        msg = filled(msg_class, rng)
        values = yaml.safe_load(message_to_yaml(msg))
        assert list(values) == list(msg.get_fields_and_field_types())
        back = msg_class()
        set_message_fields(back, values)
        assert back == msg


def test_nested_lists_of_messages_convert_both_ways() -> None:
    msg = DiagnosticArray(header=Header(stamp=STAMP), status=[
        DiagnosticStatus(level=DiagnosticStatus.WARN, name='saip_controller: inputs',
                         message='1 inputs refused', hardware_id='kuka_lwr4plus',
                         values=[KeyValue(key='refused_setpoint_frame', value='1')]),
    ])
    values = yaml.safe_load(message_to_yaml(msg))
    assert values['status'][0]['values'] == [{'key': 'refused_setpoint_frame', 'value': '1'}]
    # rclpy gives byte fields as bytes; YAML shows them as characters, as rosidl_runtime_py
    assert values['status'][0]['level'] == '\x01'
    back = DiagnosticArray()
    set_message_fields(back, values)
    assert back == msg
    values['status'][0]['level'] = 2  # as a user types it
    set_message_fields(back, values)
    assert back.status[0].level == DiagnosticStatus.ERROR


def test_no_arr_names_the_element_type_and_length_as_ros2cli() -> None:
    fields = message_to_dict(joint_state(), no_arr=True)
    assert fields['position'] == '<sequence type: double, length: 3>'
    assert fields['name'] == '<sequence type: string, length: 3>'
    covariance = message_to_dict(PoseWithCovarianceStamped(), no_arr=True)['pose']['covariance']
    assert covariance == '<array type: double[36]>'
    assert message_to_dict(String(data='hello'), no_str=True) == {'data': '<string length: <5>>'}


def test_truncation_keeps_the_first_elements_then_an_ellipsis() -> None:
    msg = UInt8MultiArray(data=list(range(10)))
    assert message_to_dict(msg, truncate_length=3)['data'] == [0, 1, 2, '...']
    assert message_to_dict(String(data='abcdef'), truncate_length=4) == {'data': 'abcd...'}
    assert message_to_dict(msg)['data'] == list(range(10))


def test_pub_keywords_stamp_headers_and_times_with_the_given_clock() -> None:
    msg = PoseStamped()
    set_message_fields(msg, {'header': 'auto', 'pose': {'position': {'x': 0.45}}},
                       now=lambda: STAMP)
    assert msg.header == Header(stamp=STAMP, frame_id='')
    assert (msg.pose.position.x, msg.pose.orientation.w) == (0.45, 1.0)
    stamped = Header()
    set_message_fields(stamped, {'stamp': 'now', 'frame_id': 'f'}, now=lambda: STAMP)
    assert stamped == Header(stamp=STAMP, frame_id='f')


def test_integers_in_yaml_fill_double_fields() -> None:
    msg = Float64()
    set_message_fields(msg, {'data': 2})
    assert msg.data == 2.0
    assert isinstance(msg.data, float)


@pytest.mark.parametrize(('msg', 'values', 'reason'), [
    (Float64(), {'dat': 1.0}, "dat: no such field in std_msgs/msg/Float64 (fields: data)"),
    (Float64(), {'data': 'fast'}, "data: expected double, got 'fast'"),
    (Float64(), {'data': True}, 'data: expected double, got True'),
    (Float64(), {'data': [1.0]}, 'data: expected double, got [1.0]'),
    (Int32(), {'data': 1.5}, 'data: expected int32, got 1.5'),
    (Int32(), {'data': 2**40}, 'data: 1099511627776 is out of int32'),
    (UInt8MultiArray(), {'data': [1, -1]}, 'data[1]: -1 is out of uint8 [0, 255]'),
    (PoseWithCovarianceStamped(), {'pose': {'covariance': [0.0] * 35}},
     'pose.covariance: expected 36 elements, got 35'),
    (JointState(), {'position': 1.0}, 'position: expected a list, got 1.0'),
    (JointState(), {'position': [0.1, 'x']}, "position[1]: expected double, got 'x'"),
    (PoseStamped(), {'pose': {'position': {'w': 1}}},
     'pose.position.w: no such field in geometry_msgs/msg/Point (fields: x, y, z)'),
    (PoseStamped(), {'header': 'auto'}, 'header: expected a mapping of field names'),
])
def test_values_that_do_not_fit_are_refused_with_the_field_path(
    msg: object, values: dict, reason: str
) -> None:
    with pytest.raises(MessageFieldError) as err:
        set_message_fields(msg, values)  # no clock: `auto` and `now` are plain strings
    assert str(err.value).startswith(reason)


def test_nan_and_infinity_pass_through_both_ways() -> None:
    msg = JointState(position=[math.nan, math.inf, -math.inf])
    values = yaml.safe_load(message_to_yaml(msg))
    back = JointState()
    set_message_fields(back, values)
    assert math.isnan(back.position[0])
    assert list(back.position[1:]) == [math.inf, -math.inf]
