"""Hostile files: every public loader answers a damaged or crafted file with FileFormatError naming the file.

Each npz loader is fed the same catalogue of files made from one valid file
of its format (see ``NPZ_CASES``): empty, truncated, bits flipped, members
missing, of other dtypes or shapes, NaN/inf values, negative counts, JSON
null / wrong types / deep nesting as metadata, a huge declared row count in a
tiny file, a zip member declaring 4 GiB, other kinds of file, a directory,
object (pickle) arrays. JSON loaders get their own catalogue (``JSON_CASES``).
A flipped bit may hit a field nothing reads (a zip timestamp): then the file
must load and give exactly the original contents. ``test_count`` records how
many files are tried.
"""

import io
import json
import os
import shutil
import struct
import warnings
import zipfile

import numpy as np
import pytest
from explauto.experiment.log import ExperimentLog
from explauto.utils.config import make_configuration

from explauto_bimanual._io import DEFLATE_MAX_RATIO, FileFormatError, load_json, load_npz
from explauto_bimanual.artefacts import load_reaching, save_reaching
from explauto_bimanual.experiments import BimanualExperiment, CheckpointWarning, ContextGoalBabbling, EventLearner
from explauto_bimanual.interest_models import ContextDiscretizedProgress, ReachabilityMaps
from explauto_bimanual.sensorimotor_models import ContextNearestNeighbor
from explauto_bimanual.sensorimotor_models.mappings import AbsoluteMap, TwoSIPMap, _Map

CONF = make_configuration([-1.0] * 3, [1.0] * 3, [-2.0] * 2, [2.0] * 2)


# ---------------------------------------------------------------- one valid file per npz loader
def _context_nn(d):
    sm = ContextNearestNeighbor(CONF, random_state=0)
    rng = np.random.default_rng(0)
    for _ in range(30):
        sm.update(rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 2))
    sm.save(d / "model.npz")
    return d / "model.npz"


def _mapping(d):
    f = TwoSIPMap(6, 0, random_state=0)
    rng = np.random.default_rng(1)
    for _ in range(20):
        f.update(actuator_pos=rng.random((1, 2)), actuator_vel=rng.random((1, 2)) - 0.5,
                 target_pos=rng.random((1, 2)), target_vel=rng.random((1, 2)) - 0.5)
    f.save(d / "map.npz")
    return d / "map.npz"


def _abs_map(d):
    f = AbsoluteMap([-1.0] * 3, [1.0] * 3, n_sips=1, random_state=0)
    rng = np.random.default_rng(2)
    for _ in range(20):
        f.update(rng.uniform(-1, 1, 3), rng.random(2))
    f.save(d / "abs.npz")
    return d / "abs.npz"


def _progress(d):
    im = ContextDiscretizedProgress(CONF, [3, 4], x_card=16, random_state=0)
    rng = np.random.default_rng(3)
    for _ in range(40):
        im.update_goal(rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2))
    im.save(d / "im.npz")
    return d / "im.npz"


def _reach(d):
    maps = ReachabilityMaps(sips=(0, 6), extent=(-1.0, 1.0, -1.0, 1.0), cell=0.1, kernel_size=4, random_state=0)
    for p in np.random.default_rng(4).uniform(-1, 1, (10, 2)):
        maps.add(0, p)
        maps.add(6, -p)
    maps.save(d / "reach.npz")
    return d / "reach.npz"


def _log(d):
    log = ExperimentLog(CONF, [3, 4], [0, 1, 2])
    rng = np.random.default_rng(5)
    for _ in range(6):
        log.add("choice", rng.random(2))
        log.add("inference", rng.random(3))
    log.eval_errors = [[0.5, 0.25]]
    log.save(str(d / "log.npz"))
    return d / "log.npz"


def _learner(d):
    learner = EventLearner(n_sips=8, random_state=0)
    rng = np.random.default_rng(6)
    for _ in range(5):
        learner.pair_map(6, 0).update(actuator_pos=rng.random((1, 2)), actuator_vel=rng.random((1, 2)) - 0.5,
                                      target_pos=rng.random((1, 2)), target_vel=rng.random((1, 2)) - 0.5)
    learner.errors = [0.5, 0.25]
    learner.save(str(d / "learner.npz"))
    return d / "learner.npz"


def _checkpoint(d):
    run = d / "run"
    xp = ContextGoalBabbling(random_state=0, eval_every=0, checkpoint_dir=run, checkpoint_every=20)
    xp.run(20)
    return run / "ckpt-000000020.npz"


def _load_learner(path):
    return EventLearner.load(str(path))


def _reaching(d):
    from explauto_bimanual.environments import BimanualTorso

    world = BimanualTorso().world
    poses = world.body_poses()
    rng = np.random.default_rng(4)
    examples = {"goals": rng.uniform(-1, 2, (2, 4)), "reached": rng.uniform(-1, 2, (2, 4)),
                "commands": rng.uniform(-1, 1, (2, 6)), "body_poses": np.stack([poses, poses + 0.1])}
    save_reaching(str(d / "reaching.npz"), examples, world.geometry())
    return d / "reaching.npz"


NPZ_LOADERS = {
    "context_nn": (_context_nn, ContextNearestNeighbor.load, lambda m: m.get_state()[0]),
    "mapping": (_mapping, _Map.load, lambda m: m.get_state()[0]),
    "absolute_map": (_abs_map, AbsoluteMap.load, lambda m: m.get_state()[0]),
    "interest_model": (_progress, ContextDiscretizedProgress.load, lambda m: m.get_state()[0]),
    "reachability": (_reach, ReachabilityMaps.load, lambda m: m.get_state()[0]),
    "experiment_log": (_log, lambda p: ExperimentLog.from_file(str(p)),
                       lambda log: {k: np.asarray(v) for k, v in log._logs.items()}),
    "event_learner": (_learner, _load_learner, lambda m: m.get_state()[0]),
    "reaching": (_reaching, lambda p: load_reaching(str(p)), lambda loaded: loaded[0]),
    "checkpoint": (_checkpoint, lambda p: BimanualExperiment.resume(os.path.dirname(p)),
                   lambda xp: {k: v for k, v in xp.get_state()[0].items() if not k.startswith("log/")}),
}


# ---------------------------------------------------------------- the catalogue of hostile npz files
def _members(path):
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return arrays, json.loads(str(arrays.pop("__meta__")[()]))


def _write(path, arrays, meta_text, allow_object=False):
    members = dict(arrays)
    if meta_text is not None:
        members["__meta__"] = np.array(meta_text)
    buf = io.BytesIO()
    np.savez_compressed(buf, **members) if not allow_object else np.savez(buf, **members)
    path.write_bytes(buf.getvalue())


def _float_members(arrays):
    return [k for k, v in arrays.items() if v.dtype.kind == "f" and v.size]


def _int_meta_paths(meta, prefix=()):
    """Paths to every int in the metadata (counts, steps, sizes)."""
    out = []
    items = meta.items() if isinstance(meta, dict) else enumerate(meta) if isinstance(meta, list) else []
    for k, v in items:
        if isinstance(v, bool):
            continue
        if isinstance(v, int):
            out.append(prefix + (k,))
        elif isinstance(v, (dict, list)) and k != "rng":
            out += _int_meta_paths(v, prefix + (k,))
    return out


def _set_path(meta, keys, value):
    meta = json.loads(json.dumps(meta))
    node = meta
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value
    return meta


def _huge_member(name, shape):
    """A deflated .npy member whose header declares ``shape`` float64 but which holds 24 bytes of data."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": shape})
    return name + ".npy", header.getvalue() + bytes(24)


def _zip_with(path, original, extra_members=(), drop=(), compression=zipfile.ZIP_DEFLATED):
    with zipfile.ZipFile(original) as src, zipfile.ZipFile(path, "w", compression) as dst:
        for info in src.infolist():
            if info.filename not in drop:
                dst.writestr(info.filename, src.read(info.filename))
        for name, data in extra_members:
            dst.writestr(name, data)


def _declare_size(path, original, size):
    """Patch the zip directory so the first member declares ``size`` uncompressed bytes."""
    data = bytearray(original.read_bytes())
    for sig, off in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):  # local header, central directory entry
        i = data.find(sig)
        data[i + off:i + off + 4] = struct.pack("<I", size)
    path.write_bytes(bytes(data))


def npz_cases(original):
    """(name, writer(path)) pairs: hostile variants of the valid file ``original``."""
    raw = original.read_bytes()
    arrays, meta = _members(original)
    text = json.dumps(meta | {"format": meta.get("format")})
    full = json.loads(text)
    cases = [
        ("empty", lambda p: p.write_bytes(b"")),
        ("directory", lambda p: p.mkdir()),
        ("text", lambda p: p.write_text("rows,1,2,3\n")),
        ("png", lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))),
        ("npy", lambda p: p.write_bytes(_npy_bytes(np.zeros((3, 3))))),
        ("zip of text", lambda p: _zip_text(p)),
        ("no meta", lambda p: _write(p, arrays, None)),
        ("meta null", lambda p: _write(p, arrays, "null")),
        ("meta list", lambda p: _write(p, arrays, "[1, 2]")),
        ("meta number", lambda p: _write(p, arrays, "3.5")),
        ("meta not json", lambda p: _write(p, arrays, "{'format': 1")),
        ("meta deep", lambda p: _write(p, arrays, "[" * 100000 + "]" * 100000)),
        ("meta nested 200", lambda p: _write(p, arrays, json.dumps(_set_path(full, ("x",), _nest(200))))),
        ("meta as numbers", lambda p: _write(p, dict(arrays, __meta__=np.arange(3.0)), None)),
        ("object member", lambda p: _write(p, dict(arrays, evil=np.array([{"a": 1}], dtype=object)), text,
                                           allow_object=True)),
        ("object meta", lambda p: _write(p, dict(arrays, __meta__=np.array([text], dtype=object)), None,
                                         allow_object=True)),
        ("huge rows", lambda p: _zip_with(p, original, [_huge_member("rows", (10**11, 3))], drop=("rows.npy",))),
        ("huge extra", lambda p: _zip_with(p, original, [_huge_member("zz", (10**11, 3))])),
        ("declares 4 GiB", lambda p: _declare_size(p, original, 2**32 - 2)),
        ("negative shape", lambda p: _zip_with(p, original, [_bad_header("zz", "(-5, 3)")])),
        ("not npy member", lambda p: _zip_with(p, original, [("notes.txt", b"hello")])),
        ("bzip2", lambda p: _zip_with(p, original, compression=zipfile.ZIP_BZIP2)),
        ("duplicate member", lambda p: _duplicate(p, original)),
    ]
    for n in sorted({1, 10, 30, len(raw) // 3, len(raw) // 2, len(raw) - 30, len(raw) - 1}):
        cases.append(("truncated %d" % n, lambda p, n=n: p.write_bytes(raw[:n])))
    for frac in (0.02, 0.1, 0.25, 0.4, 0.5, 0.6, 0.75, 0.9, 0.97, 0.995):
        at = int(frac * (len(raw) - 1))
        cases.append(("bit flip at %d" % at, lambda p, at=at: p.write_bytes(_flip(raw, at))))
    for key in arrays:
        cases.append(("missing %s" % key, lambda p, k=key: _write(p, {a: v for a, v in arrays.items() if a != k},
                                                                   text)))
        for dt in ("<U4", "complex128", "M8[s]", [("a", "<f8")]):
            cases.append(("%s as %s" % (key, dt), lambda p, k=key, dt=dt: _write(
                p, dict(arrays, **{k: np.zeros(arrays[k].shape, dtype=dt)}), text)))
        a = arrays[key]
        shapes = {(a.size + 1,), a.shape + (2,), (0,) + a.shape[1:] if a.ndim > 1 else (2, 2)}
        if a.ndim == 2:
            shapes |= {(a.shape[0], a.shape[1] + 1), a.shape[::-1]}
        for shape in shapes - {a.shape}:
            cases.append(("%s shape %s" % (key, shape), lambda p, k=key, s=shape: _write(
                p, dict(arrays, **{k: np.ones(s)}), text)))
    for key in _float_members(arrays):
        for bad in (np.nan, np.inf, -np.inf):
            def writer(p, k=key, bad=bad):
                v = arrays[k].copy()
                v.flat[v.size // 2] = bad
                _write(p, dict(arrays, **{k: v}), text)
            cases.append(("%s holds %s" % (key, bad), writer))
        cases.append(("%s holds 1e200" % key, lambda p, k=key: _write(p, dict(arrays, **{k: arrays[k] + 1e200}), text)))
        cases.append(("%s negative" % key, lambda p, k=key: _write(p, dict(arrays, **{k: arrays[k] - 1e3}), text)))
    for keys in _int_meta_paths(meta):
        cases.append(("meta %s = -1" % "/".join(map(str, keys)),
                      lambda p, keys=keys: _write(p, arrays, json.dumps(_set_path(full, keys, -1)))))
    for key in meta:
        if key in ("format", "version"):
            continue
        for bad in (None, "text", 3.5, [], {}, _nest(300)):
            cases.append(("meta %s = %.20r" % (key, bad), lambda p, k=key, b=bad: _write(
                p, arrays, json.dumps(_set_path(full, (k,), b)))))
    cases.append(("format null", lambda p: _write(p, arrays, json.dumps(_set_path(full, ("format",), None)))))
    cases.append(("version true", lambda p: _write(p, arrays, json.dumps(_set_path(full, ("version",), True)))))
    return cases


def _nest(depth):
    v = [0]
    for _ in range(depth):
        v = [v]
    return v


def _npy_bytes(a):
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


def _zip_text(p):
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("readme.txt", "not arrays")


def _bad_header(name, shape_text):
    text = "{'descr': '<f8', 'fortran_order': False, 'shape': %s, }" % shape_text
    text += " " * (63 - len(text) % 64) + "\n"
    return name + ".npy", b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text)) + text.encode() + bytes(8)


def _duplicate(p, original):
    _zip_with(p, original)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile warns about the duplicate name
        with zipfile.ZipFile(p, "a") as z, zipfile.ZipFile(original) as src:
            first = src.infolist()[0].filename
            z.writestr(first, src.read(first))


def _flip(raw, at):
    b = bytearray(raw)
    b[at] ^= 0x10
    return bytes(b)


def _all_npz_cases():
    import tempfile
    from pathlib import Path

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for loader, (make, _, _) in NPZ_LOADERS.items():
            d = Path(tmp) / loader
            d.mkdir()
            out += [(loader, name) for name, _ in npz_cases(make(d))]
    return out


NPZ_CASES = _all_npz_cases()


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    """loader -> (its valid file, the state loaded from it)."""
    out = {}
    for loader, (make, load, state) in NPZ_LOADERS.items():
        d = tmp_path_factory.mktemp(loader)
        path = make(d)
        out[loader] = (path, state(load(path)))
    return out


def _assert_equal_states(a, b):
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize("loader, case", NPZ_CASES, ids=["%s: %s" % c for c in NPZ_CASES])
def test_hostile_npz_file(loader, case, originals, tmp_path):
    original, expected = originals[loader]
    make, load, state = NPZ_LOADERS[loader]
    if loader == "checkpoint":  # the checkpoint's directory, with only the hostile checkpoint in it
        shutil.copytree(os.path.dirname(original), tmp_path / "run")
        path = tmp_path / "run" / os.path.basename(original)
        os.unlink(path)
    else:
        path = tmp_path / os.path.basename(original)
    writer = dict(npz_cases(original))[case]
    writer(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", CheckpointWarning)
            obj = load(path)
    except FileFormatError as exc:
        assert os.path.basename(path) in str(exc)
        return
    # only a bit flip in a field nothing reads may load, giving the original contents; and a value the format
    # allows in that member (NaN marks a missing goal in a log, a negative coordinate, a large competence)
    assert case.startswith("bit flip") or case.endswith(VALUE_CASES) or _legitimate(loader, case), \
        "loaded: %s" % case
    got = state(obj)
    if case.startswith("bit flip"):
        _assert_equal_states(got, expected)


VALUE_CASES = ("holds nan", "holds inf", "holds -inf", "holds 1e200", "negative")
# contents the format allows, which a loader cannot tell from the original's
LEGITIMATE = {("interest_model", "meta measure = 'text'")}  # the measure is stored by name, for information
LEGITIMATE |= {("experiment_log", "meta " + c) for c in (  # a log without bounds, evaluations, ragged topics
    "conf = None", "eval_errors = []", "eval_at = None", "eval_at = []", "ragged_topics = {}")}
LEGITIMATE |= {("event_learner", c) for c in ("errors shape (3,)", "meta triples = []", "meta two_points = []")}
# records of topics of no fixed width: any other shape may be genuine
FREE_WIDTH_TOPICS = ("tuples", "perception", "goal_error", "absolute_goal")


# reaching examples: a world without shapes, a shape made static, commands of any width
LEGITIMATE |= {("reaching", "meta geometry = []"), ("reaching", "commands shape (2, 7)")}


def _legitimate(loader, case):
    if (loader, case) in LEGITIMATE:
        return True
    if loader == "reaching" and case.startswith("meta geometry/") and case.endswith("/body = -1"):
        return True
    return loader == "checkpoint" and any(case.startswith("log/topic:%s shape (" % t) for t in FREE_WIDTH_TOPICS)


def test_a_huge_declared_size_is_refused_before_allocating(tmp_path, originals):
    # the file: a few hundred bytes declaring 1e11 rows (3.6 TiB); refused from its header
    original, _ = originals["context_nn"]
    path = tmp_path / "huge.npz"
    _zip_with(path, original, [_huge_member("rows", (10**11, 3))], drop=("rows.npy",))
    assert path.stat().st_size < 5000
    with pytest.raises(FileFormatError, match="huge.npz.*rows.*declares shape \\(100000000000, 3\\)"):
        load_npz(path, fmt="explauto-bimanual/context-nn", version=1)
    _declare_size(path, original, 2**32 - 2)
    with pytest.raises(FileFormatError, match="declares 4294967294 bytes.*ratio %d" % DEFLATE_MAX_RATIO):
        load_npz(path, fmt="explauto-bimanual/context-nn", version=1)


def test_a_highly_compressed_genuine_file_loads(tmp_path):
    # zeros deflate ~1000:1, within the bound: genuine files are never refused by it
    from explauto_bimanual._io import save_npz

    save_npz(tmp_path / "zeros.npz", {"z": np.zeros(2_000_000)}, {}, fmt="t", version=1)
    assert (tmp_path / "zeros.npz").stat().st_size < 2_000_000 * 8 / 500
    arrays, _ = load_npz(tmp_path / "zeros.npz", fmt="t", version=1)
    assert arrays["z"].shape == (2_000_000,) and not arrays["z"].any()


def test_pickles_are_never_unpickled(tmp_path, monkeypatch):
    import pickle

    calls = []
    monkeypatch.setattr(pickle, "loads", lambda *a, **k: calls.append(a))
    monkeypatch.setattr(pickle, "load", lambda *a, **k: calls.append(a))
    buf = io.BytesIO()
    np.savez(buf, rows=np.array([object()], dtype=object), __meta__=np.array('{"format": "t", "version": 1}'))
    (tmp_path / "p.npz").write_bytes(buf.getvalue())
    with pytest.raises(FileFormatError, match="pickle"):
        load_npz(tmp_path / "p.npz", fmt="t", version=1)
    assert calls == []


# ---------------------------------------------------------------- JSON files
def json_cases(original_text):
    doc = json.loads(original_text)
    cases = [
        ("empty", lambda p: p.write_bytes(b"")),
        ("directory", lambda p: p.mkdir()),
        ("null", lambda p: p.write_text("null")),
        ("list", lambda p: p.write_text("[1, 2, 3]")),
        ("string", lambda p: p.write_text('"checkpoint"')),
        ("binary", lambda p: p.write_bytes(bytes(range(256)))),
        ("latin-1", lambda p: p.write_bytes(original_text.encode("utf-8") + b"\xff")),
        ("deep", lambda p: p.write_text("[" * 100000 + "]" * 100000)),
        ("nested 200", lambda p: p.write_text(json.dumps(dict(doc, x=_nest(200))))),
        ("huge (sparse 65 MiB)", lambda p: _sparse(p, 65 * 2**20)),
        ("NaN", lambda p: p.write_text("NaN")),
    ]
    for n in sorted({1, len(original_text) // 2, len(original_text) - 1}):
        cases.append(("truncated %d" % n, lambda p, n=n: p.write_text(original_text[:n])))
    for key in doc:
        for bad in (None, "text", -1, 3.5, [], {}):
            cases.append(("%s = %.20r" % (key, bad), lambda p, k=key, b=bad: p.write_text(json.dumps(dict(doc,
                                                                                                     **{k: b})))))
    for frac in (0.1, 0.5, 0.9):
        at = int(frac * (len(original_text) - 1))
        cases.append(("bit flip at %d" % at, lambda p, at=at: p.write_bytes(_flip(original_text.encode(), at))))
    return cases


def _sparse(p, size):
    with open(p, "wb") as f:
        f.truncate(size)


def _cgb_dir(d, steps=40, every=20):  # CGB checkpoints at its canonical steps, every 20
    xp = ContextGoalBabbling(random_state=0, eval_every=0, checkpoint_dir=d, checkpoint_every=every)
    xp.run(steps)
    return xp


@pytest.fixture(scope="module")
def cgb_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("cgb") / "run"
    xp = _cgb_dir(d)
    return d, {k: v for k, v in xp.get_state()[0].items() if not k.startswith("log/")}


LATEST = json.dumps({"checkpoint": "ckpt-000000040.npz", "step": 40})
CONFIG = json.dumps({"kind": "cgb", "class": "ContextGoalBabbling", "config": {"random_state": 0}})


@pytest.mark.parametrize("case", [c for c, _ in json_cases(LATEST)])
def test_hostile_latest_json_falls_back_to_the_newest_checkpoint(case, cgb_run, tmp_path):
    d0, expected = cgb_run
    d = tmp_path / "run"
    shutil.copytree(d0, d)
    os.unlink(d / "latest.json")
    dict(json_cases(LATEST))[case](d / "latest.json")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        xp = BimanualExperiment.resume(d)
    state = {k: v for k, v in xp.get_state()[0].items() if not k.startswith("log/")}
    if xp.current_step == 40:
        _assert_equal_states(state, expected)
    else:  # a flipped bit or a value naming the older checkpoint: that one, as named
        assert xp.current_step == 20
    named = {w.message.args[0] for w in caught if issubclass(w.category, CheckpointWarning)}
    doc = None
    try:
        doc = json.loads((d / "latest.json").read_text())
    except (ValueError, OSError, UnicodeDecodeError, RecursionError):
        pass
    if not (isinstance(doc, dict) and doc.get("checkpoint") in ("ckpt-000000040.npz", "ckpt-000000020.npz")):
        assert any("latest.json" in m and "ckpt-000000040.npz" in m for m in named), named


@pytest.mark.parametrize("case", [c for c, _ in json_cases(CONFIG)])
def test_hostile_config_json(case, cgb_run, tmp_path):
    d0, expected = cgb_run
    d = tmp_path / "run"
    shutil.copytree(d0, d)
    os.unlink(d / "config.json")
    dict(json_cases(CONFIG))[case](d / "config.json")
    from explauto_bimanual.experiments import CheckpointError

    try:
        xp = BimanualExperiment.resume(d)
    except (FileFormatError, CheckpointError) as exc:
        assert "config.json" in str(exc) or str(d) in str(exc)
        return
    assert case.startswith("bit flip") or case.startswith("kind"), case  # 'kind' is not read on resume
    assert xp.current_step == 40


def test_resume_falls_back_to_the_older_checkpoint_and_says_so(cgb_run, tmp_path):
    d0, _ = cgb_run
    d = tmp_path / "run"
    shutil.copytree(d0, d)
    older = BimanualExperiment.resume(d0)  # reference: what step 20 resumed...
    (d / "ckpt-000000040.npz").write_bytes((d / "ckpt-000000040.npz").read_bytes()[:1000])
    with pytest.warns(CheckpointWarning, match="resumed from ckpt-000000020.npz.*ckpt-000000040.npz"):
        xp = BimanualExperiment.resume(d)
    assert xp.current_step == 20
    reference = ContextGoalBabbling(random_state=0, eval_every=0)
    reference.run(20)
    _assert_equal_states({k: v for k, v in xp.get_state()[0].items() if not k.startswith("log/")},
                         {k: v for k, v in reference.get_state()[0].items() if not k.startswith("log/")})
    assert older.current_step == 40


def test_missing_latest_json_uses_the_newest_checkpoint_and_says_so(cgb_run, tmp_path):
    d0, expected = cgb_run
    d = tmp_path / "run"
    shutil.copytree(d0, d)
    os.unlink(d / "latest.json")
    with pytest.warns(CheckpointWarning, match="latest.json is missing.*ckpt-000000040.npz|ckpt-000000040.npz.*"
                                               "latest.json is missing"):
        xp = BimanualExperiment.resume(d)
    assert xp.current_step == 40
    _assert_equal_states({k: v for k, v in xp.get_state()[0].items() if not k.startswith("log/")}, expected)


def test_no_usable_checkpoint_is_an_error_not_a_restart(cgb_run, tmp_path):
    d0, _ = cgb_run
    d = tmp_path / "run"
    shutil.copytree(d0, d)
    for name in ("ckpt-000000040.npz", "ckpt-000000020.npz"):
        (d / name).write_bytes(b"")
    with pytest.raises(FileFormatError, match="no usable checkpoint.*ckpt-000000040.npz.*ckpt-000000020.npz"):
        BimanualExperiment.resume(d)
    for name in ("ckpt-000000040.npz", "ckpt-000000020.npz"):
        os.unlink(d / name)
    with pytest.raises(FileFormatError, match="latest.json names ckpt-000000040.npz, which is missing"):
        BimanualExperiment.resume(d)


def test_config_without_any_checkpoint_is_a_fresh_start(tmp_path):
    # a run stopped before its first checkpoint: config.json alone, step 0 (documented)
    d = tmp_path / "run"
    xp = ContextGoalBabbling(random_state=0, eval_every=0, checkpoint_dir=d, checkpoint_every=50)
    xp.run(3)
    assert sorted(os.listdir(d)) == [".lock", "config.json"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert BimanualExperiment.resume(d).current_step == 0


def test_latest_json_cannot_name_a_file_outside_the_directory(cgb_run, tmp_path):
    d0, _ = cgb_run
    d = tmp_path / "run"
    shutil.copytree(d0, d)
    shutil.copy(d / "ckpt-000000020.npz", tmp_path / "ckpt-000000099.npz")
    (d / "latest.json").write_text(json.dumps({"checkpoint": "../ckpt-000000099.npz", "step": 99}))
    with pytest.warns(CheckpointWarning, match="names no checkpoint file"):
        assert BimanualExperiment.resume(d).current_step == 40


STUDY_DOC = json.dumps({"study": "explauto-bimanual", "scale": "tiny", "seed": 0, "objects": ["box"],
                        "bbb_delta": "grasp_region", "n_neighbors": 3, "version": "0", "code": "x"})


@pytest.mark.parametrize("case", [c for c, _ in json_cases(STUDY_DOC)])
def test_hostile_study_json(case, tmp_path):
    from explauto_bimanual.study import Study, StudyDirectoryError

    out = tmp_path / "study"
    out.mkdir()
    (out / "figures").mkdir()
    dict(json_cases(STUDY_DOC))[case](out / "study.json")
    with pytest.raises((FileFormatError, StudyDirectoryError)) as exc:
        Study(out, scale="tiny", seed=0, resume=True, objects=("box",))
    if exc.type is FileFormatError:
        assert "study.json" in str(exc.value)


DONE = json.dumps({"final_error": 0.5, "tuples": 10})


@pytest.mark.parametrize("case", [c for c, _ in json_cases(DONE)])
def test_hostile_stage_metrics(case, tmp_path):
    path = tmp_path / "done.json"
    dict(json_cases(DONE))[case](path)
    try:
        doc = load_json(path, what="a stage's metrics (done.json)")
    except FileFormatError as exc:
        assert "done.json" in str(exc)
        return
    assert isinstance(doc, dict)


RESULT = json.dumps({"algorithm": "cgb", "config": "delta_left", "seed": 0, "n_iter": 20, "params": {},
                     "eval_at": [1, 11], "curve": [0.9, 0.5], "final_error": 0.5, "tuples": 20, "seconds": 1.5})


@pytest.mark.parametrize("case", [c for c, _ in json_cases(RESULT)])
def test_hostile_sweep_run_result(case, tmp_path):
    from explauto_bimanual.sweep import _load_result

    path = tmp_path / "cgb-delta_left-seed0.json"
    dict(json_cases(RESULT))[case](path)
    try:
        result = _load_result(str(path), "delta_left", 0)
    except FileFormatError as exc:
        assert path.name in str(exc)
        return
    assert case.startswith("bit flip") or case.split(" = ")[0] in ("algorithm", "n_iter", "params") \
        or case in ("final_error = None", "final_error = 3.5", "seconds = 3.5")
    assert result["config"] == "delta_left" and result["seed"] == 0


@pytest.mark.parametrize("case", ["empty", "null", "deep", "truncated 1", "binary", "directory"])
def test_hostile_sweep_marker(case, tmp_path):
    from explauto_bimanual.sweep import run_sweep

    out = tmp_path / "sweep"
    out.mkdir()
    dict(json_cases(json.dumps({"sweep": "explauto-bimanual"})))[case](out / "sweep-config.json")
    with pytest.raises(FileFormatError, match="sweep-config.json"):
        run_sweep(str(out), "cgb", ["delta_left"], [0], 5, resume=True, progress=False)


def test_failed_set_state_leaves_the_models_unchanged(originals):
    for loader in ("interest_model", "reachability", "context_nn"):
        path, _ = originals[loader]
        obj = NPZ_LOADERS[loader][1](path)
        before = obj.get_state()
        arrays, meta = before[0].copy(), json.loads(json.dumps(before[1]))
        key = _float_members(arrays)[0]
        arrays[key] = arrays[key].copy()
        arrays[key].flat[0] = np.nan
        with pytest.raises(ValueError):
            obj.set_state(arrays, meta)
        after = obj.get_state()
        _assert_equal_states(after[0], before[0])
        assert after[1] == before[1]


def test_count():
    """Hostile files tried (recorded in the README's reliability section)."""
    n_json = sum(len(json_cases(t)) for t in (LATEST, CONFIG, STUDY_DOC, DONE, RESULT)) + 6
    print("hostile files: %d npz (%d loaders) + %d JSON = %d" % (len(NPZ_CASES), len(NPZ_LOADERS), n_json,
                                                                 len(NPZ_CASES) + n_json))
    assert len(NPZ_CASES) > 300
