"""The study's figure files: reaching examples round trip, and shapes that place no recorded body are refused."""

import json

import numpy as np
import pytest

from explauto_bimanual._io import FileFormatError
from explauto_bimanual.artefacts import load_reaching, save_reaching
from explauto_bimanual.environments import BimanualTorso


def _examples(world, n=3):
    rng = np.random.default_rng(0)
    return {"goals": rng.uniform(-1, 2, (n, 4)), "reached": rng.uniform(-1, 2, (n, 4)),
            "commands": rng.uniform(-1, 1, (n, 6)), "body_poses": np.stack([world.body_poses()] * n)}


def test_reaching_examples_round_trip(tmp_path):
    world = BimanualTorso().world
    examples = _examples(world)
    save_reaching(str(tmp_path / "r.npz"), examples, world.geometry())
    arrays, meta = load_reaching(str(tmp_path / "r.npz"))
    for key, value in examples.items():
        np.testing.assert_array_equal(arrays[key], value)
    assert meta["sips"] == ["s0", "s3"]
    assert json.loads(json.dumps(world.geometry())) == meta["geometry"]


@pytest.mark.parametrize("change", [
    {"body": 99}, {"body": -2}, {"body": True}, {"kind": "blob"}, {"vertices": [[0.0, 0.0]]},
    {"vertices": "square"}, {"vertices": [[0.0, "a"], [1.0, 0.0], [1.0, 1.0]]}])
def test_a_shape_placing_no_recorded_body_is_refused(change, tmp_path):
    world = BimanualTorso().world
    geometry = world.geometry()
    k = next(i for i, g in enumerate(geometry) if g["kind"] == "poly" and g["body"] >= 0)
    geometry[k] = dict(geometry[k], **change)
    save_reaching(str(tmp_path / "r.npz"), _examples(world), geometry)
    with pytest.raises(FileFormatError, match="r.npz"):
        load_reaching(str(tmp_path / "r.npz"))


def test_reaching_arrays_that_do_not_fit_each_other_are_refused(tmp_path):
    world = BimanualTorso().world
    examples = _examples(world)
    examples["reached"] = examples["reached"][:2]
    save_reaching(str(tmp_path / "r.npz"), examples, world.geometry())
    with pytest.raises(FileFormatError, match="'reached'"):
        load_reaching(str(tmp_path / "r.npz"))
