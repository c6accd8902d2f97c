"""The ORB-SLAM3 worker process: ``python -m gcac.evaluate.slam_worker FOLDER``.

Reads ``FOLDER/job.json`` (mode, vocabulary), ``settings.yaml``, ``left.npy`` (and
``right.npy``), ``t_s.npy``; tracks every frame with ``pyorbslam3``; writes
``FOLDER/result.npz`` (``states``, ``poses_wc``, ``map_points`` per frame). Run by
:func:`gcac.evaluate.slam.run_orbslam3`, which owns the timeout: this process may crash or
hang without taking the bench with it.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np


def main(folder: str) -> int:
    import pyorbslam3

    folder = Path(folder)
    job = json.loads((folder / "job.json").read_text())
    left = np.load(folder / "left.npy", mmap_mode="r")
    right = np.load(folder / "right.npy", mmap_mode="r") if job["mode"] == "stereo" else None
    t_s = np.load(folder / "t_s.npy")
    pace_s = float(job.get("pace_s", 0.0))
    sensor = pyorbslam3.Sensor.STEREO if right is not None else pyorbslam3.Sensor.MONOCULAR
    slam = pyorbslam3.Slam(job["vocab"], str(folder / "settings.yaml"), sensor)
    n = len(left)
    states = np.zeros(n, np.int64)
    poses = np.full((n, 4, 4), np.nan)
    points = np.zeros(n, np.int64)
    try:
        for i in range(n):
            img = np.ascontiguousarray(left[i])
            if right is None:
                res = slam.track_monocular(img, float(t_s[i]))
            else:
                res = slam.track_stereo(img, np.ascontiguousarray(right[i]), float(t_s[i]))
            if pace_s > 0:
                time.sleep(pace_s)         # the mapping thread's time between frames
            states[i] = int(res.state.value)
            points[i] = int(res.num_tracked_points)
            if res.pose_valid:
                poses[i] = np.asarray(res.pose_wc, float)
    finally:
        slam.shutdown()
    np.savez(folder / "result.npz", states=states, poses_wc=poses, map_points=points)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
