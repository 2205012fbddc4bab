"""``mvrec.pipelines.vfh_aspects``: what learn_aspects says of a model it cannot learn."""

from __future__ import annotations

import pytest

from mvrec.errors import InputError
from mvrec.geometry import CameraIntrinsics
from mvrec.perception.segmentation import SegmentationConfig
from mvrec.pipelines.vfh_aspects import learn_aspects

K = CameraIntrinsics.default(160, 120)


@pytest.mark.parametrize(("distance", "said"), [(None, "1.5"), (1.2, "1.2")])
def test_a_model_too_small_to_learn_is_said_to_be_so_from_the_database_s_own_distance(distance, said):
    # The views are rendered from learn_aspects' fixed distance (the paper's 1.5 m), not from
    # where a sequence sees the objects (mvrec run on a tabletop: about 1 m).  The message
    # said "from 1.5 m", which a user read as the scene's distance; it names what it is.
    from mvrec.sim.objects import box

    tiny = box(rng=0, size=0.05, name="tiny")
    kw = {} if distance is None else {"distance": distance}
    with pytest.raises(InputError, match="no model could be learnt") as e:
        learn_aspects([tiny], intrinsics=K, segmentation=SegmentationConfig(), skip_unlearnable=True, **kw)
    assert f"rendered {said} m from it (the aspect database's fixed viewing distance" in str(e.value)
    assert "not the distance a sequence sees the objects at" in str(e.value)
