"""The one vector / scalar check (cdsm_core/runtime/input_checks.py) the nodes' message parsing
and the controllers share: one argument order, one message form (``name: ...``), one reason
per kind of fault, and the controllers' errors are the same Rejected the nodes count."""
import array

import numpy as np
import pytest

from cdsm_core import load_robot
from cdsm_core.control import registry
from cdsm_core.control.interface import JointReference, JointSample
from cdsm_core.runtime.input_checks import Rejected, check_scalar, check_vector

CONFIG = 'config/controllers.yaml'


@pytest.mark.parametrize('values,reason', [
    ([1.0, 2.0], 'length'), (np.zeros((3, 1)), 'length'), ([1.0, np.nan, 2.0], 'nonfinite'),
    (array.array('d', [1.0, 2.0, float('inf')]), 'nonfinite'), ([10 ** 400, 0, 0], 'nonfinite'),
    (['a', 'b', 'c'], 'type'), (3.0, 'type'), (None, 'type'),
])
def test_bad_vectors_are_rejected_with_their_reason_and_name(values, reason):
    with pytest.raises(Rejected, match=r'^position\[2\]:') as caught:
        check_vector(values, 3, 'position[2]')
    assert caught.value.reason == reason


def test_good_vectors_come_back_as_new_float_arrays():
    source = np.array([1.0, 2.0, 3.0])
    out = check_vector(source, 3, 'q')
    assert out.dtype == float and np.array_equal(out, source) and out is not source
    assert np.array_equal(check_vector(array.array('d', [1, 2, 3]), 3, 'q'), source)
    assert np.array_equal(check_vector([1, 2, 3], 3, 'q'), source)         # ints become floats
    assert check_vector([], 3, 'effort', optional=True) is None
    with pytest.raises(Rejected, match='^effort:'):
        check_vector([], 3, 'effort')
    big = np.full(3, 1e308)                                                 # the sum overflows, entries do not
    assert np.array_equal(check_vector(big, 3, 'q'), big)


@pytest.mark.parametrize('value,nonnegative,reason', [
    (float('nan'), False, 'nonfinite'), (float('inf'), False, 'nonfinite'), ('x', False, 'type'),
    (-1e-9, True, 'range'), (10 ** 400, False, 'nonfinite'),
])
def test_bad_scalars(value, nonnegative, reason):
    with pytest.raises(Rejected, match='^dt:') as caught:
        check_scalar(value, 'dt', nonnegative=nonnegative)
    assert caught.value.reason == reason
    assert check_scalar(0.0, 'dt', nonnegative=True) == 0.0 and check_scalar(3, 'dt') == 3.0


def test_a_controller_rejects_like_a_node():
    robot = load_robot('config/robot.yaml')
    ctrl = registry.make('theorem1', robot, CONFIG)
    zero = np.zeros(robot.n)
    ctrl.reset(0.0, JointSample(zero, zero))
    with pytest.raises(Rejected, match='^dq_d: entry \\[1\\] is nan') as caught:
        ctrl.update(0.0, 0.004, JointSample(zero, zero), JointReference(zero, np.array([0.0, np.nan, 0.0]), zero))
    assert caught.value.reason == 'nonfinite' and isinstance(caught.value, ValueError)
