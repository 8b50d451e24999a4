"""BoundedMemo: one object per equal parameters, the oldest dropped past the limit."""

import dataclasses

import numpy as np
import pytest

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import prototype_scalars
from biped_zmp.model.smart import smart_linkage
from biped_zmp.util.memo import BoundedMemo


def test_equal_parameters_share_one_object_and_the_oldest_is_dropped():
    built = []
    memo = BoundedMemo(lambda key: built.append(key) or [key], limit=2)
    first = memo(1)
    assert memo(1) is first and built == [1]
    memo(2)
    memo(3)  # drops 1, the oldest
    assert len(memo) == 2 and built == [1, 2, 3]
    assert memo(1) is not first and built == [1, 2, 3, 1]


def test_a_key_function_keys_the_kept_objects():
    built = []
    memo = BoundedMemo(lambda params: built.append(params) or list(params), limit=4, key=len)
    first = memo((1, 2))
    assert memo((3, 4)) is first and built == [(1, 2)]  # equal keys: the first one's object
    assert memo((5,)) == [5] and len(memo) == 2
    memo.clear()
    assert len(memo) == 0 and memo((1, 2)) is not first


def test_unhashable_parameters_are_built_every_time():
    memo = BoundedMemo(lambda key: [len(key)], limit=4)
    key = [np.zeros(2)]
    assert memo(key) is not memo(key) and len(memo) == 0


def test_limit_below_one_is_refused_by_name():
    with pytest.raises(ValueError, match="BoundedMemo.limit"):
        BoundedMemo(list, limit=0)


def test_linkages_and_scalars_are_shared_by_equal_parameters():
    trunk = PrototypeParams().trunk_smart
    assert smart_linkage(trunk) is smart_linkage(dataclasses.replace(trunk))
    assert prototype_scalars(PrototypeParams()) is prototype_scalars(PrototypeParams())
