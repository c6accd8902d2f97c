"""Write a run's frames for a user's own SLAM: the EuRoC / ASL folder layout and rosbag2.

Both writers take the frames as the controller saw them (:meth:`write` once per frame, then
:meth:`close`), so any controller's image stream can be replayed into another stack. What
is written (docs/export.md has the full description):

- **Timestamps** are the mid-exposure instant, ``stamp_ns + exposure_us * 500`` ns: the
  instant ``meta["pose_wc"]`` refers to, so image and ground truth share one clock. The
  exposure start stays beside it (``exposure.csv``; the rosbag's exposure topics).
- **Images** as captured: uint8 as 8-bit PNG / ``mono8`` (``bgr8`` for colour, OpenCV's
  channel order), uint16 (10-16 significant bits) as 16-bit PNG / ``mono16`` holding the raw
  values (a 12-bit image stays in 0..4095); float images in [0, 1] are scaled to 16 bits
  (said in the log, as they are not bit-identical).
- **Ground truth** from ``meta["pose_wc"]`` (4x4 camera-to-world, OpenCV camera axes): the
  *camera* pose of cam0, written as EuRoC's body pose (so the body frame is cam0 and
  cam0's ``T_BS`` is the identity). Frames without a pose are exported without ground
  truth, and the log says how many.
- **Stereo**: ``meta["right_image"]`` becomes cam1 (``T_BS`` from ``meta["right_pose_wc"]``
  relative to the left pose, or ``baseline_m`` along x).
- Frames whose timestamp does not increase (a re-delivered frame) would overwrite an image:
  they are skipped and counted in the log, never silently.

Errors about the destination (an existing non-empty folder, a file in the way, no
``rosbags``) are raised by :func:`check_destination` before any frame is grabbed.
"""
from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

__all__ = ["EXPORT_FORMATS", "check_destination", "EurocWriter", "Rosbag2Writer",
           "read_euroc", "read_rosbag2", "frame_time_ns", "pose_to_euroc"]

#: Export formats and what ``gcac run`` calls their option.
EXPORT_FORMATS = {"euroc": "--save-euroc", "rosbag2": "--save-rosbag2"}

_GT_HEADER = ("#timestamp [ns]", "p_RS_R_x [m]", "p_RS_R_y [m]", "p_RS_R_z [m]", "q_RS_w []",
              "q_RS_x []", "q_RS_y []", "q_RS_z []")
_EXPOSURE_HEADER = ("#timestamp [ns]", "exposure_us", "gain_db", "exposure_start_ns")


# -- shared pieces ---------------------------------------------------------------------------
def frame_time_ns(frame) -> int:
    """Mid-exposure time of ``frame``, ns: ``stamp_ns + round(exposure_us * 500)``."""
    return int(frame.stamp_ns) + int(round(float(frame.exposure_us) * 500.0))


def pose_to_euroc(pose_wc) -> tuple:
    """``(x, y, z, qw, qx, qy, qz)`` of a 4x4 camera-to-world pose (metres; Hamilton unit
    quaternion with ``qw >= 0``). ValueError unless it is a finite rigid transform."""
    from scipy.spatial.transform import Rotation
    t = np.asarray(pose_wc, dtype=float)
    if t.shape != (4, 4) or not np.all(np.isfinite(t)):
        raise ValueError(f"pose_wc must be a finite 4x4 matrix, got shape {t.shape}")
    r = t[:3, :3]
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise ValueError("pose_wc's rotation block is not a rotation")
    qx, qy, qz, qw = Rotation.from_matrix(r).as_quat()
    if qw < 0:
        qx, qy, qz, qw = -qx, -qy, -qz, -qw
    return (*t[:3, 3], qw, qx, qy, qz)


def _pose_from_euroc(row) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    x, y, z, qw, qx, qy, qz = (float(v) for v in row)
    t = np.eye(4)
    t[:3, :3] = Rotation.from_quat([qx, qy, qz, qw]).as_matrix()
    t[:3, 3] = (x, y, z)
    return t


def _storable(image: np.ndarray) -> tuple[np.ndarray, bool]:
    """``(image as uint8 / uint16, converted)``: float in [0, 1] becomes 16 bits."""
    image = np.asarray(image)
    if image.dtype in (np.uint8, np.uint16):
        return np.ascontiguousarray(image), False
    if image.dtype.kind == "f":
        with np.errstate(invalid="ignore"):
            out = np.rint(np.clip(np.nan_to_num(image, nan=0.0), 0.0, 1.0) * 65535.0)
        return out.astype(np.uint16), True
    raise ValueError(f"cannot export a {image.dtype} image (uint8, uint16 or float in [0, 1])")


def _right_offset(frame) -> np.ndarray:
    """cam1 in the cam0 (body) frame, 4x4: from ``right_pose_wc`` or ``baseline_m``."""
    meta = frame.meta
    if meta.get("right_pose_wc") is not None and meta.get("pose_wc") is not None:
        return np.linalg.inv(np.asarray(meta["pose_wc"], float)) @ np.asarray(
            meta["right_pose_wc"], float)
    t = np.eye(4)
    t[0, 3] = float(meta.get("baseline_m", 0.0))
    return t


class _Counts:
    """What a writer saw, for the log lines its ``close`` returns."""

    def __init__(self):
        self.frames = self.posed = self.stereo = self.skipped = self.converted = 0
        self.last_ns = None
        self.first = None

    def accept(self, frame) -> int | None:
        """The frame's time, or None (and counted) when it does not increase."""
        ns = frame_time_ns(frame)
        if self.last_ns is not None and ns <= self.last_ns:
            self.skipped += 1
            return None
        self.last_ns = ns
        if self.first is None:
            self.first = frame
        self.frames += 1
        return ns

    def notes(self, name: str, gt_what: str) -> list[str]:
        out = [f"{name}: {self.frames} frames"
               + (f", {self.stereo} with a right image (cam1)" if self.stereo else "")]
        if self.posed == 0:
            out.append(f"{name}: no frame carried meta['pose_wc']: no {gt_what} written "
                       "(images, timestamps, exposure and gain only)")
        elif self.posed < self.frames:
            out.append(f"{name}: {self.frames - self.posed} of {self.frames} frames had no "
                       f"pose: {gt_what} has {self.posed} rows")
        if self.stereo and self.stereo < self.frames:
            out.append(f"{name}: {self.frames - self.stereo} frames had no right image")
        if self.skipped:
            out.append(f"{name}: {self.skipped} frames skipped: their timestamp did not "
                       "increase (re-delivered frames)")
        if self.converted:
            out.append(f"{name}: {self.converted} float images scaled to 16 bits")
        return out


class _Writer:
    """``close`` once (a second call returns the same log lines) and the context manager;
    a writer implements ``_finish() -> (name, ground-truth file, extra log lines)``."""

    _notes: list | None = None

    def close(self) -> list[str]:
        """Finish the files; the log lines (frames, what had no ground truth or no
        intrinsics, skipped frames); a second call returns the same lines."""
        if self._notes is None:
            name, gt_what, extra = self._finish()
            self._notes = self._counts.notes(name, gt_what) + extra
        return self._notes

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def check_destination(path, kind: str, names) -> dict:
    """The export folder of each controller, or ValueError before the run starts.

    Parameters
    ----------
    path : path
        ``--save-euroc DIR`` or ``--save-rosbag2 PATH``: a folder that does not exist yet or
        is empty; each controller gets ``path / name`` (a EuRoC sequence or a rosbag2 bag).
    kind : {"euroc", "rosbag2"}
    names : sequence of str
        The controllers of the run (each once).

    Returns
    -------
    dict
        ``{name: Path}``.
    """
    if kind not in EXPORT_FORMATS:
        raise ValueError(f"export kind must be one of {', '.join(EXPORT_FORMATS)}, got {kind!r}")
    option = EXPORT_FORMATS[kind]
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{option} {path}: a file is in the way (give a new or empty folder)")
    if path.is_dir() and any(path.iterdir()):
        raise ValueError(f"{option} {path}: the folder exists and is not empty (give a new or "
                         "empty folder; nothing is overwritten)")
    parent = next((p for p in (path, *path.parents) if p.exists()), Path("."))
    if not parent.is_dir():
        raise ValueError(f"{option} {path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path}: {parent} is not writable")
    names = list(names)
    if len(set(names)) != len(names):
        raise ValueError(f"{option}: a controller is listed twice ({', '.join(names)}); each "
                         "gets its own folder, named after it")
    for name in names:
        if not name or any(c in name for c in "/\\\0") or name in (".", ".."):
            raise ValueError(f"{option}: controller name {name!r} cannot name a folder")
    if kind == "rosbag2":
        try:
            import rosbags  # noqa: F401
        except ImportError:
            raise ValueError(f"{option} needs the rosbags library: pip install 'gcac[export]'") \
                from None
    return {name: path / name for name in names}


# -- EuRoC -----------------------------------------------------------------------------------
class EurocWriter(_Writer):
    """A EuRoC / ASL sequence: ``folder/mav0/cam0/data/<timestamp_ns>.png`` + ``data.csv``,
    ``exposure.csv``, ``sensor.yaml``; ``cam1`` for stereo; ``state_groundtruth_estimate0``
    when frames carry poses (module docstring).

    Parameters
    ----------
    folder : path
        The sequence folder (created; must not hold a ``mav0`` yet).
    """

    def __init__(self, folder):
        self.folder = Path(folder)
        self.mav0 = self.folder / "mav0"
        if self.mav0.exists():
            raise ValueError(f"{self.mav0} exists already; nothing is overwritten")
        (self.mav0 / "cam0" / "data").mkdir(parents=True)
        self._counts = _Counts()
        self._files = {}
        self._open("cam0", "data.csv", ("#timestamp [ns]", "filename"))
        self._open("cam0", "exposure.csv", _EXPOSURE_HEADER)

    def _open(self, cam, name, header):
        fh = open(self.mav0 / cam / name, "w", newline="")
        writer = csv.writer(fh)
        writer.writerow(header)
        self._files[(cam, name)] = (fh, writer)

    def _row(self, cam, name, row):
        self._files[(cam, name)][1].writerow(row)

    def _image(self, cam: str, ns: int, image) -> None:
        import cv2
        data, converted = _storable(image)
        self._counts.converted += converted
        path = self.mav0 / cam / "data" / f"{ns}.png"
        if not cv2.imwrite(str(path), data):
            raise OSError(f"could not write {path}")
        self._row(cam, "data.csv", (ns, path.name))

    def write(self, frame) -> None:
        """Add one frame (images, timestamp, settings, pose when present)."""
        ns = self._counts.accept(frame)
        if ns is None:
            return
        settings = (ns, repr(float(frame.exposure_us)), repr(float(frame.gain_db)),
                    int(frame.stamp_ns))
        self._image("cam0", ns, frame.image)
        self._row("cam0", "exposure.csv", settings)
        meta = frame.meta or {}
        if meta.get("right_image") is not None:
            if ("cam1", "data.csv") not in self._files:
                (self.mav0 / "cam1" / "data").mkdir(parents=True)
                self._open("cam1", "data.csv", ("#timestamp [ns]", "filename"))
                self._open("cam1", "exposure.csv", _EXPOSURE_HEADER)
                self._right = _right_offset(frame)
            self._image("cam1", ns, meta["right_image"])
            self._row("cam1", "exposure.csv", settings)
            self._counts.stereo += 1
        if meta.get("pose_wc") is not None:
            if ("state_groundtruth_estimate0", "data.csv") not in self._files:
                (self.mav0 / "state_groundtruth_estimate0").mkdir()
                self._open("state_groundtruth_estimate0", "data.csv", _GT_HEADER)
            self._row("state_groundtruth_estimate0", "data.csv",
                      (ns, *(repr(float(v)) for v in pose_to_euroc(meta["pose_wc"]))))
            self._counts.posed += 1

    def _sensor_yaml(self, cam: str, t_bs: np.ndarray, frame, rate_hz: float) -> None:
        image = np.asarray(frame.image)
        h, w = image.shape[:2]
        k = (frame.meta or {}).get("K")
        lines = ["sensor_type: camera",
                 f"comment: gcac export, {cam}; T_BS is {cam} in the body frame, which is "
                 "cam0 (the ground truth is cam0's pose)",
                 "T_BS:", "  cols: 4", "  rows: 4",
                 "  data: [" + ", ".join(repr(float(v)) for v in np.asarray(t_bs).ravel()) + "]",
                 f"rate_hz: {rate_hz:.6g}",
                 f"resolution: [{w}, {h}]",
                 f"bit_depth: {int(frame.bits) if image.dtype == np.uint16 else 8}"]
        if k is not None:
            k = np.asarray(k, float)
            lines += ["camera_model: pinhole",
                      "intrinsics: [" + ", ".join(repr(float(k[i, j])) for i, j in
                                            ((0, 0), (1, 1), (0, 2), (1, 2))) + "]",
                      "distortion_model: radial-tangential",
                      "distortion_coefficients: [0.0, 0.0, 0.0, 0.0]"]
        (self.mav0 / cam / "sensor.yaml").write_text("\n".join(lines) + "\n")

    def _finish(self):
        for fh, _ in self._files.values():
            fh.close()
        c, extra = self._counts, []
        if c.first is not None:
            span_s = (c.last_ns - frame_time_ns(c.first)) * 1e-9
            rate = (c.frames - 1) / span_s if c.frames > 1 and span_s > 0 else 0.0
            self._sensor_yaml("cam0", np.eye(4), c.first, rate)
            if ("cam1", "data.csv") in self._files:
                self._sensor_yaml("cam1", self._right, c.first, rate)
            if (c.first.meta or {}).get("K") is None:
                extra.append(f"{self.folder}: no meta['K']: sensor.yaml has no intrinsics")
        return str(self.folder), "state_groundtruth_estimate0/data.csv", extra


def _read_csv(path: Path) -> list[list[str]]:
    with open(path, newline="") as fh:
        return [row for row in csv.reader(fh) if row and not row[0].startswith("#")]


def read_euroc(folder) -> dict:
    """Read back a sequence written by :class:`EurocWriter`.

    Returns
    -------
    dict
        ``stamps_ns`` (ndarray int64), ``images`` (list of arrays as stored), ``exposure_us``,
        ``gain_db``, ``exposure_start_ns``; ``right_images`` (or None); ``gt_stamps_ns`` and
        ``poses_wc`` ((N, 4, 4); both None without ground truth).
    """
    import cv2
    mav0 = Path(folder) / "mav0"

    def images(cam):
        rows = _read_csv(mav0 / cam / "data.csv")
        return (np.array([int(r[0]) for r in rows], np.int64),
                [cv2.imread(str(mav0 / cam / "data" / r[1]), cv2.IMREAD_UNCHANGED) for r in rows])

    stamps, imgs = images("cam0")
    settings = _read_csv(mav0 / "cam0" / "exposure.csv")
    out = {"stamps_ns": stamps, "images": imgs,
           "exposure_us": np.array([float(r[1]) for r in settings]),
           "gain_db": np.array([float(r[2]) for r in settings]),
           "exposure_start_ns": np.array([int(r[3]) for r in settings], np.int64),
           "right_images": None, "gt_stamps_ns": None, "poses_wc": None}
    if (mav0 / "cam1").is_dir():
        out["right_stamps_ns"], out["right_images"] = images("cam1")
    gt = mav0 / "state_groundtruth_estimate0" / "data.csv"
    if gt.exists():
        rows = _read_csv(gt)
        out["gt_stamps_ns"] = np.array([int(r[0]) for r in rows], np.int64)
        out["poses_wc"] = np.array([_pose_from_euroc(r[1:8]) for r in rows]).reshape(-1, 4, 4)
    return out


# -- rosbag2 ---------------------------------------------------------------------------------
#: Topics of a bag and their message types (``cam1`` and the pose only when present).
ROSBAG2_TOPICS = {
    "/cam0/image_raw": "sensor_msgs/msg/Image",
    "/cam0/camera_info": "sensor_msgs/msg/CameraInfo",
    "/cam0/exposure_us": "std_msgs/msg/Float64",
    "/cam0/gain_db": "std_msgs/msg/Float64",
    "/cam1/image_raw": "sensor_msgs/msg/Image",
    "/cam1/camera_info": "sensor_msgs/msg/CameraInfo",
    "/ground_truth/pose": "geometry_msgs/msg/PoseStamped",
}


def _typestore():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_HUMBLE)


def _encoding(image: np.ndarray) -> tuple[str, int]:
    """ROS image encoding and bytes per pixel of a stored (uint8 / uint16) image."""
    colour = image.ndim == 3
    if image.dtype == np.uint8:
        return ("bgr8", 3) if colour else ("mono8", 1)
    return ("bgr16", 6) if colour else ("mono16", 2)


class Rosbag2Writer(_Writer):
    """A rosbag2 (sqlite3) of the frames, written with ``rosbags`` (``pip install
    'gcac[export]'``). Topics: :data:`ROSBAG2_TOPICS`; every message of a frame has the
    frame's mid-exposure time as header stamp and bag time.

    Parameters
    ----------
    path : path
        The bag folder (must not exist).
    """

    def __init__(self, path):
        from rosbags.rosbag2 import Writer
        self.path = Path(path)
        if self.path.exists():
            raise ValueError(f"{self.path} exists already; nothing is overwritten")
        self._ts = _typestore()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=8)
        self._writer.open()
        self._conns = {}
        self._counts = _Counts()
        self._unknown_k = False

    def _send(self, topic: str, msg, ns: int) -> None:
        msgtype = ROSBAG2_TOPICS[topic]
        if topic not in self._conns:
            self._conns[topic] = self._writer.add_connection(topic, msgtype, typestore=self._ts)
        self._writer.write(self._conns[topic], ns, self._ts.serialize_cdr(msg, msgtype))

    def _header(self, ns: int, frame_id: str):
        t = self._ts.types
        return t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000,
                                                  nanosec=ns % 1_000_000_000),
            frame_id=frame_id)

    def _image_msg(self, image, ns: int, frame_id: str):
        data, converted = _storable(image)
        self._counts.converted += converted
        encoding, bpp = _encoding(data)
        h, w = data.shape[:2]
        raw = np.frombuffer(data.astype(data.dtype.newbyteorder("<"), copy=False).tobytes(),
                            np.uint8)
        return self._ts.types["sensor_msgs/msg/Image"](
            header=self._header(ns, frame_id), height=h, width=w, encoding=encoding,
            is_bigendian=0, step=w * bpp, data=raw)

    def _info_msg(self, frame, ns: int, frame_id: str, tx_m: float = 0.0):
        t = self._ts.types
        h, w = np.asarray(frame.image).shape[:2]
        k = (frame.meta or {}).get("K")
        if k is None:
            self._unknown_k = True
            k = np.zeros((3, 3))
        k = np.asarray(k, float)
        p = np.zeros((3, 4))
        p[:, :3] = k
        p[0, 3] = -k[0, 0] * tx_m   # ROS: Tx = -fx * baseline for the right camera
        return t["sensor_msgs/msg/CameraInfo"](
            header=self._header(ns, frame_id), height=h, width=w,
            distortion_model="plumb_bob", d=np.zeros(5), k=k.ravel(), r=np.eye(3).ravel(),
            p=p.ravel(), binning_x=0, binning_y=0,
            roi=t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0,
                                                     width=0, do_rectify=False))

    def write(self, frame) -> None:
        """Add one frame (image, camera info, exposure, gain; cam1 and pose when present)."""
        ns = self._counts.accept(frame)
        if ns is None:
            return
        t = self._ts.types
        self._send("/cam0/image_raw", self._image_msg(frame.image, ns, "cam0"), ns)
        self._send("/cam0/camera_info", self._info_msg(frame, ns, "cam0"), ns)
        self._send("/cam0/exposure_us",
                   t["std_msgs/msg/Float64"](data=float(frame.exposure_us)), ns)
        self._send("/cam0/gain_db", t["std_msgs/msg/Float64"](data=float(frame.gain_db)), ns)
        meta = frame.meta or {}
        if meta.get("right_image") is not None:
            right = _right_offset(frame)
            self._send("/cam1/image_raw", self._image_msg(meta["right_image"], ns, "cam1"), ns)
            self._send("/cam1/camera_info",
                       self._info_msg(frame, ns, "cam1", tx_m=float(right[0, 3])), ns)
            self._counts.stereo += 1
        if meta.get("pose_wc") is not None:
            x, y, z, qw, qx, qy, qz = pose_to_euroc(meta["pose_wc"])
            pose = t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z),
                orientation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))
            self._send("/ground_truth/pose",
                       t["geometry_msgs/msg/PoseStamped"](header=self._header(ns, "world"),
                                                          pose=pose), ns)
            self._counts.posed += 1

    def _finish(self):
        self._writer.close()
        extra = ([f"{self.path}: no meta['K']: camera_info K is all zeros (uncalibrated)"]
                 if self._unknown_k else [])
        return str(self.path), "/ground_truth/pose", extra


def read_rosbag2(path) -> dict:
    """Read back a bag written by :class:`Rosbag2Writer` (keys as :func:`read_euroc`'s, plus
    ``camera_info_k`` ((N, 3, 3)), ``bag_stamps_ns`` and, with stereo, ``right_baseline_m``
    (from cam1's projection matrix, ``-P[0, 3] / P[0, 0]``))."""
    from rosbags.rosbag2 import Reader
    ts = _typestore()
    topics: dict = {}
    with Reader(Path(path)) as reader:
        for conn, stamp, raw in reader.messages():
            topics.setdefault(conn.topic, []).append(
                (stamp, ts.deserialize_cdr(raw, conn.msgtype)))

    def image(msg):
        dtype = np.uint8 if msg.encoding in ("mono8", "bgr8") else np.dtype("<u2")
        channels = 3 if msg.encoding.startswith("bgr") else 1
        arr = np.frombuffer(bytes(msg.data), dtype).reshape(msg.height, msg.width, channels)
        return (arr[..., 0] if channels == 1 else arr).astype(
            np.uint8 if dtype == np.uint8 else np.uint16)

    def stamp(msg):
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    cam0 = topics.get("/cam0/image_raw", [])
    out = {"bag_stamps_ns": np.array([s for s, _ in cam0], np.int64),
           "stamps_ns": np.array([stamp(m) for _, m in cam0], np.int64),
           "images": [image(m) for _, m in cam0],
           "exposure_us": np.array([m.data for _, m in topics.get("/cam0/exposure_us", [])]),
           "gain_db": np.array([m.data for _, m in topics.get("/cam0/gain_db", [])]),
           "camera_info_k": np.array([np.asarray(m.k).reshape(3, 3)
                                      for _, m in topics.get("/cam0/camera_info", [])]),
           "right_images": None, "gt_stamps_ns": None, "poses_wc": None}
    if "/cam1/image_raw" in topics:
        out["right_images"] = [image(m) for _, m in topics["/cam1/image_raw"]]
        out["right_baseline_m"] = np.array([-m.p[3] / m.p[0] if m.p[0] else np.nan
                                            for _, m in topics["/cam1/camera_info"]])
    if "/ground_truth/pose" in topics:
        msgs = [m for _, m in topics["/ground_truth/pose"]]
        out["gt_stamps_ns"] = np.array([stamp(m) for m in msgs], np.int64)
        out["poses_wc"] = np.array([_pose_from_euroc(
            (m.pose.position.x, m.pose.position.y, m.pose.position.z, m.pose.orientation.w,
             m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z))
            for m in msgs]).reshape(-1, 4, 4)
    return out
