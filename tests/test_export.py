"""Export for a user's own SLAM: EuRoC folders and rosbag2 bags read back exactly (images
bit-identical, timestamps, poses, exposure and gain); bad destinations fail before a run."""
import csv
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gcac.cli import main
from gcac.evaluate import export as E
from gcac.types import Frame

K = np.array([[400.0, 0, 159.5], [0, 400.0, 119.5], [0, 0, 1]])
BASELINE_M = 0.12


def _pose(i, rng):
    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec(rng.normal(0, 0.5, 3)).as_matrix()
    t[:3, 3] = rng.normal(0, 2, 3)
    return t


def _frames(n=6, *, dtype=np.uint8, bits=8, colour=False, poses=True, stereo=True, seed=0):
    rng = np.random.default_rng(seed)
    top = 2 ** bits - 1
    shape = (24, 32, 3) if colour else (24, 32)
    out = []
    for i in range(n):
        meta = {}
        if poses:
            meta.update(pose_wc=_pose(i, rng), K=K)
        if stereo:
            right = meta["pose_wc"].copy() if poses else np.eye(4)
            right[:3, 3] += right[:3, 0] * BASELINE_M
            meta.update(right_image=rng.integers(0, top + 1, shape).astype(dtype),
                        right_pose_wc=right, baseline_m=BASELINE_M)
        out.append(Frame(rng.integers(0, top + 1, shape).astype(dtype),
                         float(rng.uniform(100, 20000)), float(rng.uniform(0, 12)),
                         stamp_ns=i * 33_333_333 + 17, bits=bits, meta=meta))
    return out


def _write(writer, frames):
    with writer as w:
        for f in frames:
            w.write(f)
    return writer


WRITERS = {"euroc": (E.EurocWriter, E.read_euroc), "rosbag2": (E.Rosbag2Writer, E.read_rosbag2)}
KINDS = ["euroc", "rosbag2"]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("dtype, bits, colour", [(np.uint8, 8, False), (np.uint16, 12, False),
                                                 (np.uint16, 16, False), (np.uint8, 8, True),
                                                 (np.uint16, 10, True)])
def test_round_trip_is_exact(tmp_path, kind, dtype, bits, colour):
    frames = _frames(dtype=dtype, bits=bits, colour=colour)
    cls, read = WRITERS[kind]
    _write(cls(tmp_path / "seq"), frames)
    back = read(tmp_path / "seq")
    assert len(back["images"]) == len(frames)
    for f, img, right in zip(frames, back["images"], back["right_images"]):
        assert img.dtype == f.image.dtype and np.array_equal(img, f.image)
        assert np.array_equal(right, f.meta["right_image"])
    mid = [f.stamp_ns + round(f.exposure_us * 500) for f in frames]
    assert list(back["stamps_ns"]) == mid and list(back["gt_stamps_ns"]) == mid
    assert list(back["exposure_us"]) == [f.exposure_us for f in frames]
    assert list(back["gain_db"]) == [f.gain_db for f in frames]
    np.testing.assert_allclose(back["poses_wc"], [f.meta["pose_wc"] for f in frames],
                               atol=1e-12)


def test_euroc_layout_sensor_yaml_and_stereo_extrinsics(tmp_path):
    frames = _frames()
    notes = _write(E.EurocWriter(tmp_path / "seq"), frames).close()
    mav0 = tmp_path / "seq" / "mav0"
    for sub in ("cam0/data.csv", "cam0/exposure.csv", "cam0/sensor.yaml", "cam1/data.csv",
                "cam1/sensor.yaml", "state_groundtruth_estimate0/data.csv"):
        assert (mav0 / sub).is_file(), sub
    yaml0 = (mav0 / "cam0" / "sensor.yaml").read_text()
    assert "resolution: [32, 24]" in yaml0 and "intrinsics: [400.0, 400.0, 159.5, 119.5]" in yaml0
    yaml1 = (mav0 / "cam1" / "sensor.yaml").read_text()
    data = [float(v) for v in yaml1.split("data: [")[1].split("]")[0].split(",")]
    np.testing.assert_allclose(np.reshape(data, (4, 4))[:3, 3], [BASELINE_M, 0, 0], atol=1e-9)
    first_ns = frames[0].stamp_ns + round(frames[0].exposure_us * 500)
    assert (mav0 / "cam0" / "data" / f"{first_ns}.png").is_file()
    assert notes == [f"{tmp_path / 'seq'}: 6 frames, 6 with a right image (cam1)"]


def test_euroc_ground_truth_is_read_by_evo(tmp_path):
    evo = pytest.importorskip("evo.tools.file_interface", reason="evo not installed")
    frames = _frames(stereo=False)
    _write(E.EurocWriter(tmp_path / "seq"), frames)
    traj = evo.read_euroc_csv_trajectory(
        str(tmp_path / "seq/mav0/state_groundtruth_estimate0/data.csv"))
    np.testing.assert_allclose(traj.poses_se3, [f.meta["pose_wc"] for f in frames], atol=1e-9)


@pytest.mark.parametrize("kind", KINDS)
def test_frames_without_poses_export_images_and_say_there_is_no_ground_truth(tmp_path, kind):
    frames = _frames(poses=False, stereo=False)
    cls, read = WRITERS[kind]
    notes = _write(cls(tmp_path / "seq"), frames).close()
    back = read(tmp_path / "seq")
    assert len(back["images"]) == 6 and back["poses_wc"] is None
    assert any("no frame carried meta['pose_wc']" in n for n in notes)
    assert any("no meta['K']" in n for n in notes)
    if kind == "euroc":
        assert not (tmp_path / "seq/mav0/state_groundtruth_estimate0").exists()


@pytest.mark.parametrize("kind", KINDS)
def test_a_repeated_timestamp_is_skipped_and_counted(tmp_path, kind):
    frames = _frames(stereo=False)
    frames.insert(3, frames[2])               # a re-delivered frame
    cls, read = WRITERS[kind]
    notes = _write(cls(tmp_path / "seq"), frames).close()
    assert len(read(tmp_path / "seq")["images"]) == 6
    assert any("1 frames skipped" in n for n in notes)


def test_float_images_are_scaled_to_16_bits_and_said_so(tmp_path):
    f = Frame(np.linspace(0, 1, 24 * 32, dtype=np.float32).reshape(24, 32), 1000.0, 0.0)
    notes = _write(E.EurocWriter(tmp_path / "seq"), [f]).close()
    img = E.read_euroc(tmp_path / "seq")["images"][0]
    assert img.dtype == np.uint16 and img[-1, -1] == 65535 and img[0, 0] == 0
    assert any("float images scaled" in n for n in notes)


def test_pose_conversion_rejects_non_rigid_and_keeps_qw_positive():
    with pytest.raises(ValueError, match="pose_wc"):
        E.pose_to_euroc(np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="rotation"):
        E.pose_to_euroc(np.diag([2.0, 1, 1, 1]))
    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec([0, 0, 3.0]).as_matrix()
    assert E.pose_to_euroc(t)[3] >= 0


@pytest.mark.parametrize("kind", KINDS)
def test_bad_destinations_raise_naming_the_option(tmp_path, kind):
    option = E.EXPORT_FORMATS[kind]
    full = tmp_path / "full"
    full.mkdir()
    (full / "x").write_text("")
    with pytest.raises(ValueError, match=f"{option}.*not empty"):
        E.check_destination(full, kind, ["AE"])
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match="file is in the way"):
        E.check_destination(tmp_path / "file", kind, ["AE"])
    with pytest.raises(ValueError, match="is not a folder"):
        E.check_destination(tmp_path / "file" / "below", kind, ["AE"])
    with pytest.raises(ValueError, match="listed twice"):
        E.check_destination(tmp_path / "new", kind, ["AE", "AE"])
    assert E.check_destination(tmp_path / "new", kind, ["AE", "GT"]) == {
        "AE": tmp_path / "new" / "AE", "GT": tmp_path / "new" / "GT"}
    assert not (tmp_path / "new").exists()       # checking creates nothing


def test_run_refuses_a_non_empty_folder_before_the_run(tmp_path, capsys):
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("mine")
    out = tmp_path / "run"
    assert main(["run", "--frames", "3", "--controller", "AE", "--no-plots", "--out", str(out),
                 "--save-euroc", str(full)]) == 2
    assert "--save-euroc" in capsys.readouterr().err
    assert not out.exists() and sorted(p.name for p in full.iterdir()) == ["keep.txt"]


def test_run_exports_each_controller_as_it_ran(tmp_path, capsys):
    out, euroc, bags = tmp_path / "run", tmp_path / "euroc", tmp_path / "bags"
    assert main(["run", "--scene", "static", "--frames", "6", "--controller", "AE", "camera-ae",
                 "--no-plots", "--out", str(out), "--json", "--save-euroc", str(euroc),
                 "--save-rosbag2", str(bags)]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["exports"]["euroc"] == {"AE": str(euroc / "AE"),
                                           "camera-ae": str(euroc / "camera-AE")}
    assert "no state_groundtruth_estimate0" in captured.err      # said, not silent
    with open(out / "trace.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for name, folder in (("AE", "AE"), ("camera-AE", "camera-AE")):
        mine = [r for r in rows if r["controller"] == name]
        for back in (E.read_euroc(euroc / folder), E.read_rosbag2(bags / folder)):
            assert list(back["exposure_us"]) == [float(r["exposure_us"]) for r in mine]
            assert list(back["gain_db"]) == [float(r["gain_db"]) for r in mine]
            mid = [int(r["stamp_ns"]) + round(float(r["exposure_us"]) * 500) for r in mine]
            assert list(back["stamps_ns"]) == mid
            assert len(back["images"]) == 6 and back["images"][0].shape == (480, 640)


def test_the_timestamp_is_the_instant_the_pose_refers_to():
    """The simulated camera's meta["t_s"] (mid-exposure, where pose_wc is given) and the
    exported timestamp agree to the nanosecond, exposure after exposure."""
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.types import Command
    cam = SimulatedCamera("static", width=32, height=24)
    for exposure_us in (1000.0, 20_000.0, 3333.0, 50_000.0):
        cam.set(Command(exposure_us, 0.0))
        frame = cam.grab()
        assert abs(E.frame_time_ns(frame) - frame.meta["t_s"] * 1e9) <= 1.0


@pytest.mark.parametrize("kind", KINDS)
def test_a_stereo_walk_through_a_world_round_trips(tmp_path, kind):
    """Real moving-world frames (gcac.scenes.world): poses, K and the right camera as the
    renderer reported them, 12-bit images bit-identical."""
    from conftest import data_path

    from gcac import control, scenes
    from gcac.cameras.simulated import SimulatedCamera
    from gcac.evaluate.loop import run_loop
    world = scenes.get(str(data_path("hdri", "royal_esplanade_2k.hdr")), path="walk",
                       lux=200.0)
    cam = SimulatedCamera(world, width=64, height=48, stereo_baseline_m=BASELINE_M,
                          output_bits=12)
    shot = []
    cls, read = WRITERS[kind]
    with cls(tmp_path / "seq") as writer:
        def keep(frame):
            shot.append(frame)
            writer.write(frame)
        run_loop(cam, control.get("camera-AE", bounds=cam.bounds), 8, on_grab=keep)
    back = read(tmp_path / "seq")
    for f, img, right in zip(shot, back["images"], back["right_images"], strict=True):
        assert np.array_equal(img, f.image) and np.array_equal(right, f.meta["right_image"])
    poses = np.array([f.meta["pose_wc"] for f in shot])
    assert np.ptp(poses[:, :3, 3], axis=0).max() > 0.01        # the camera did move
    np.testing.assert_allclose(back["poses_wc"], poses, atol=1e-12)
    if kind == "euroc":
        yaml1 = (tmp_path / "seq/mav0/cam1/sensor.yaml").read_text()
        data = [float(v) for v in yaml1.split("data: [")[1].split("]")[0].split(",")]
        np.testing.assert_allclose(np.reshape(data, (4, 4))[:3, 3], [BASELINE_M, 0, 0],
                                   atol=1e-9)
    else:
        np.testing.assert_allclose(back["camera_info_k"], [f.meta["K"] for f in shot])
        np.testing.assert_allclose(back["right_baseline_m"], BASELINE_M, rtol=1e-9)
