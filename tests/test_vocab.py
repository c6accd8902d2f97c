"""The vocabulary trainer: tree, weights, the DBoW2 text format, and ORB-SLAM3 loading it."""
from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from gcac.evaluate import vocab as V


def _groups(n_groups=3, per_group=3, seed=0):
    """Descriptors in well-separated groups: each group's members are a few bits apart."""
    rng = np.random.default_rng(seed)
    centres = rng.integers(0, 256, (n_groups, 32), dtype=np.uint8)
    rows = []
    for c in centres:
        for _ in range(per_group):
            bits = np.unpackbits(c)
            bits[rng.choice(256, 3, replace=False)] ^= 1
            rows.append(np.packbits(bits))
    return np.array(rows, dtype=np.uint8)


def test_every_training_descriptor_reaches_its_own_leaf():
    d = _groups()
    voc = V.cluster(d, np.arange(len(d)), k=3, levels=2)
    leaves = voc.transform(d)
    assert np.array_equal(voc.descriptor[leaves], d)     # a leaf per descriptor, found by descent
    assert voc.is_leaf[leaves].all()
    # the first level splits the three groups: members of a group share their level-1 node
    first = voc.parent[leaves].reshape(3, 3)
    assert (first == first[:, :1]).all() and len(set(first[:, 0])) == 3


def test_idf_weights():
    d = _groups(n_groups=2, per_group=2)
    # group 0 seen in views 0 and 1 (one descriptor each); group 1 in view 0 only
    voc = V.cluster(d, np.array([0, 1, 0, 0]), k=2, levels=2)
    w = voc.weight[voc.transform(d)]
    assert w == pytest.approx([np.log(2), np.log(2), np.log(2), np.log(2)])
    voc = V.cluster(d, np.array([0, 1, 1, 1]), k=2, levels=1)   # level-1 words: two groups
    assert voc.weight[voc.transform(d)] == pytest.approx([0, 0, np.log(2), np.log(2)])


def test_text_format_round_trips_without_trailing_newline(tmp_path):
    d = _groups(n_groups=4, per_group=5, seed=1)
    voc = V.cluster(d, np.arange(len(d)) % 3, k=3, levels=3)
    path = V.write_text(voc, tmp_path / "v.txt")
    text = path.read_text()
    assert text.startswith("3 3 0 0\n") and not text.endswith("\n")
    back = V.read_text(path)
    for name in ("parent", "is_leaf", "descriptor"):
        assert np.array_equal(getattr(back, name), getattr(voc, name)), name
    assert back.weight == pytest.approx(voc.weight, abs=1e-5)
    path.write_text(text + "\n")
    with pytest.raises(ValueError, match="empty line"):
        V.read_text(path)


@pytest.mark.parametrize("bad", [{"k": 1}, {"k": 21}, {"levels": 0}, {"levels": 2.5}])
def test_bad_tree_shape_is_a_value_error(bad):
    d = _groups()
    with pytest.raises(ValueError, match="k must|levels must"):
        V.cluster(d, np.zeros(len(d)), **{"k": 3, "levels": 2, **bad})


def test_bad_descriptors_are_a_value_error():
    with pytest.raises(ValueError, match="descriptors must"):
        V.cluster(np.zeros((4, 16), np.uint8), np.zeros(4))
    with pytest.raises(ValueError, match="image_ids"):
        V.cluster(np.zeros((4, 32), np.uint8), np.zeros(3))


def test_train_records_images_and_hashes(tmp_path):
    import cv2
    from _slam_walk import texture
    img = texture(0)[:960, :1280]
    cv2.imwrite(str(tmp_path / "a.png"), img)
    cv2.imwrite(str(tmp_path / "b.png"), img[::-1])
    (tmp_path / "notes.txt").write_text("not an image")
    rec = V.train_vocabulary(tmp_path / "out" / "v.txt", [tmp_path], k=5, levels=2)
    saved = json.loads((tmp_path / "out" / "v.txt.json").read_text())
    assert saved == rec
    assert [p["path"].rsplit("/", 1)[1] for p in rec["images"]] == ["a.png", "b.png"]
    assert all(len(p["sha256"]) == 64 for p in rec["images"])
    assert rec["views"] == 8 and rec["k"] == 5 and rec["levels"] == 2
    assert V.read_text(tmp_path / "out" / "v.txt").words == rec["words"] > 5


def test_bench_vocabulary_prefers_the_given_file_then_the_environment(tmp_path, monkeypatch):
    given = tmp_path / "given.txt"
    given.write_text("10 6 0 0")
    env = tmp_path / "ORBvoc.txt"
    env.write_text("10 6 0 0")
    monkeypatch.setenv("PYORBSLAM3_VOCAB", str(env))
    assert V.vocabulary_for_bench(given) == given
    assert V.vocabulary_for_bench() == env
    with pytest.raises(FileNotFoundError, match="vocabulary not found"):
        V.vocabulary_for_bench(tmp_path / "missing.txt")


def test_bench_vocabulary_is_trained_once_and_cached(tmp_path, monkeypatch):
    import cv2
    from _slam_walk import texture
    monkeypatch.delenv("PYORBSLAM3_VOCAB", raising=False)
    monkeypatch.setenv("GCAC_CACHE", str(tmp_path / "cache"))
    cv2.imwrite(str(tmp_path / "a.png"), texture(1)[:480, :640])
    first = V.vocabulary_for_bench(k=4, levels=2, folders=[tmp_path])
    assert first.parent == tmp_path / "cache" and first.name.startswith("vocab_k4_L2_")
    stamp = first.stat().st_mtime_ns
    assert V.vocabulary_for_bench(k=4, levels=2, folders=[tmp_path]) == first
    assert first.stat().st_mtime_ns == stamp                 # not trained again
    cv2.imwrite(str(tmp_path / "b.png"), texture(2)[:480, :640])
    assert V.vocabulary_for_bench(k=4, levels=2, folders=[tmp_path]) != first   # new images


@pytest.mark.skipif(importlib.util.find_spec("pyorbslam3") is None,
                    reason="pyorbslam3 (gcac[slam]) not installed")
def test_orbslam3_loads_a_trained_vocabulary(tmp_path):
    from _slam_walk import walk
    from gcac.evaluate.slam import run_frames
    d = _groups(n_groups=12, per_group=12, seed=2)
    path = V.write_text(V.cluster(d, np.arange(len(d)) % 7, k=4, levels=3), tmp_path / "v.txt")
    runs = run_frames(walk(4, width=320, height=240, stereo=True), mode="stereo", vocab=path)
    assert runs[0]["error"] == ""
    assert runs[0]["init_frame"] == 0            # stereo initialises on the first frame


def test_cli_trains_and_refuses_a_bad_k(tmp_path, capsys):
    import cv2
    from _slam_walk import texture
    from gcac.cli import main
    cv2.imwrite(str(tmp_path / "a.png"), texture(3)[:480, :640])
    out = tmp_path / "v.txt"
    assert main(["vocab", "--out", str(out), "--k", "4", "--levels", "2", str(tmp_path)]) == 0
    assert out.exists() and json.loads(out.with_name("v.txt.json").read_text())["k"] == 4
    assert main(["vocab", "--out", str(out), "--k", "30", str(tmp_path)]) == 2
    assert "k must be an integer in 2..20" in capsys.readouterr().err
