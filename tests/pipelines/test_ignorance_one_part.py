"""The Dempster–Shafer pipeline trained from one-part models and instance masks (a BOP dataset's).

A BOP dataset has plain meshes (no part labels) and instance masks (``mask_visib``), no part
masks.  ``single_part`` makes such a model one part, and ``train_ignorance`` takes a frame
without a part mask when every known model visible in it has one part.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mvrec.data.bop import bop_obj_ids, read_bop_dataset, write_bop_dataset
from mvrec.data.model import ObjectModel
from mvrec.errors import InputError
from mvrec.pipelines.ignorance import IgnoranceConfig, single_part, train_ignorance
from mvrec.sim.office import office_models, office_training_scenarios

CONFIG = IgnoranceConfig(pixel_stride=1)  # the 320 × 240 training images used whole


@pytest.fixture(scope="module")
def office():
    """Office models, four rendered 320 × 240 training scenes (clocks and a pencil case among
    them), and the same scenes without part masks."""
    models = office_models(0)
    scenarios = office_training_scenarios(seed=0, n_scenes=4, width=320, height=240, models=models)
    seqs = [s.simulate() for s in scenarios]
    stripped = [
        dataclasses.replace(
            s,
            ground_truth=tuple(dataclasses.replace(g, part_mask=None, part_names={}) for g in s.ground_truth),
        )
        for s in seqs
    ]
    return models, scenarios, seqs, stripped


def test_single_part_labels_every_triangle_as_one_part():
    clock = next(m for m in office_models(0) if m.name == "clock")
    assert len(clock.part_names) == 3  # body, face, stand
    one = single_part(clock, "disc")
    assert one.part_names == ("disc",) and one.name == "clock"
    assert np.array_equal(one.mesh.triangle_parts, np.zeros(len(clock.mesh.triangles)))
    assert np.array_equal(one.mesh.vertices, clock.mesh.vertices)
    with pytest.raises(InputError, match="'blob' has no mesh"):
        single_part(ObjectModel(name="blob"))
    with pytest.raises(InputError, match="part must be a non-empty name"):
        single_part(clock, "")


def test_instance_masks_train_one_part_models_as_their_part_masks_do(office):
    models, _, seqs, stripped = office
    one = [m for m in models if m.name in ("clock", "pencil_case")]  # one recogniser part each
    with_parts = train_ignorance(one, seqs, config=CONFIG).library
    from_instances = train_ignorance(one, stripped, config=CONFIG).library
    assert [(p.model, p.part) for p in from_instances.parts] == [("clock", "body"), ("pencil_case", "body")]
    for a, b in zip(with_parts.parts, from_instances.parts, strict=True):
        assert (a.model, a.part, a.n_training) == (b.model, b.part, b.n_training)
        assert (
            np.array_equal(a.histogram, b.histogram) and a.corr_min == b.corr_min and a.area_m2 == b.area_m2
        )


def test_a_plain_bop_dataset_trains_its_one_part_models(office, tmp_path):
    """Written as BOP, the mvrec extension files removed: obj_XXXXXX meshes without part labels,
    instance masks only.  single_part makes the models trainable, and the clock's histogram is the
    one learnt from the rendered scenes (depth is stored to 0.1 mm)."""
    models, scenarios, seqs, stripped = office
    seq_sets = []
    for i, (sc, s) in enumerate(zip(scenarios, stripped, strict=True)):
        root = write_bop_dataset(tmp_path / f"train{i}", s, list(sc.world.models))
        (root / "models" / "models_mvrec.json").unlink()
        for scene in (root / "test").iterdir():
            (scene / "scene_mvrec.json").unlink()
        seq, read = read_bop_dataset(root)
        assert seq.ground_truth[0].part_mask is None and all(not m.part_names for m in read)
        ids = bop_obj_ids(list(sc.world.models))
        seq_sets.append((seq, {m.name: m for m in read}, ids))
    # the same obj ids in every scene's dataset (the same world models, in the same order)
    assert all(ids == seq_sets[0][2] for _, _, ids in seq_sets)
    name = {k: f"obj_{v:06d}" for k, v in seq_sets[0][2].items()}
    plain = [seq_sets[0][1][name[c]] for c in ("clock", "pencil_case")]
    with pytest.raises(InputError, match=r"obj_000002' has no labelled parts.*one part 'body'"):
        train_ignorance(plain, [s for s, _, _ in seq_sets], config=CONFIG)
    library = train_ignorance(
        [single_part(m) for m in plain], [s for s, _, _ in seq_sets], config=CONFIG, part_groups={}
    ).library
    assert [(p.model, p.n_training) for p in library.parts] == [(name["clock"], 1), (name["pencil_case"], 1)]
    rendered = train_ignorance([m for m in models if m.name == "clock"], seqs, config=CONFIG).library.get(
        "clock", "body"
    )
    r = np.corrcoef(library.get(name["clock"], "body").histogram, rendered.histogram)[0, 1]
    assert r > 0.99, r


def test_a_frame_without_part_masks_showing_a_model_of_several_parts_is_refused(office):
    models, _, _, stripped = office
    chair = next(m for m in models if m.name == "chair")
    with pytest.raises(
        InputError, match=r"no part mask, and 'chair' \(instance \d+\) is visible with 3 parts"
    ):
        train_ignorance([chair], stripped, config=CONFIG)
    bare = dataclasses.replace(
        stripped[0],
        ground_truth=tuple(dataclasses.replace(g, instance_mask=None) for g in stripped[0].ground_truth),
    )
    with pytest.raises(InputError, match="neither a part mask nor an instance mask"):
        train_ignorance([single_part(chair)], [bare], config=CONFIG, part_groups={})
