"""A sweep's axes: their syntax, refused values, whole numbers, and keys that
depend on the inputs only."""




import numpy as np
import pytest

from granchain import Scene
from granchain.errors import InputError
from granchain.jobs import sweep


def test_axis_syntax():
    assert sweep.parse_axis("--p", "1.2,1.5,2.0") == [1.2, 1.5, 2.0]
    v = sweep.parse_axis("--v-impulse", "1e-3:1e3:13")
    assert len(v) == 13 and v[0] == pytest.approx(1e-3) and v[-1] == pytest.approx(1e3)
    np.testing.assert_allclose(np.diff(np.log10(v)), 0.5)        # two per decade
    assert sweep.parse_axis("--grains", "100:1000:3", integer=True) == [100, 316, 1000]
    assert sweep.parse_axis("--p", "1.5") == [1.5]


@pytest.mark.parametrize("text", ["1,x", "1:2", "0:1:3", "1:2:2.5", "nan", ""])
def test_bad_axis_is_refused(text):
    with pytest.raises(InputError):
        sweep.parse_axis("--p", text)


def test_whole_number_axes_are_not_rounded_silently():
    with pytest.raises(InputError, match="whole numbers"):
        sweep.parse_axis("--grains", "80.6,120", integer=True)


def test_keys_depend_on_inputs_only():
    a, b = Scene(p=1.2), Scene(p=1.2)
    assert sweep.key(a) == sweep.key(b) != sweep.key(Scene(p=1.5))
    scenes = sweep.expand(Scene(grains=100), {"p": [1.2, 1.5], "v_impulse": [1e-3, 1.0]})
    assert len({sweep.key(s) for s in scenes}) == 4
