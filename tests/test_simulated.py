"""SimulatedCamera: EMVA 1288 statistics, settings, latency, timing, determinism."""
from __future__ import annotations

import numpy as np
import pytest

from gcac.cameras.base import Camera, CameraError
from gcac.cameras.simulated import DEFAULT_BOUNDS, SimulatedCamera
from gcac.noise import SensorModel
from gcac.response.curve import ResponseCurve
from gcac.scenes import PHOTONS_PER_LUX_S, flat, get
from gcac.types import Bounds, Command

WIDE = Bounds(10.0, 100_000.0, 0.0, 24.0)  # continuous steps


def _flat_cam(level_reflectance=0.5, lux=100.0, **kw):
    kw.setdefault("width", 128)
    kw.setdefault("height", 96)
    kw.setdefault("output_bits", 12)
    kw.setdefault("latency_frames", 0)
    kw.setdefault("bounds", WIDE)
    return SimulatedCamera(flat(lux=lux, reflectance=level_reflectance), **kw)


def _mean_at(cam, exposure_us, gain_db=0.0, frames=2):
    cam.set(Command(exposure_us, gain_db))
    return np.mean([cam.grab().image.astype(float).mean() for _ in range(frames)])


def test_protocol_and_defaults():
    cam = SimulatedCamera("static", width=64, height=48)
    assert isinstance(cam, Camera)
    assert cam.bounds == DEFAULT_BOUNDS
    f = cam.grab()
    assert f.image.shape == (48, 64) and f.image.dtype == np.uint8 and f.bits == 8
    assert {"view", "homography", "light", "lux"} <= set(f.meta)


@pytest.mark.parametrize("bits,dtype", [(8, np.uint8), (10, np.uint16), (12, np.uint16)])
def test_output_bits(bits, dtype):
    cam = SimulatedCamera("static", width=64, height=48, output_bits=bits)
    cam.set(Command(100_000.0, 24.0))
    cam.grab()
    img = cam.grab().image
    assert img.dtype == dtype and int(img.max()) == 2 ** bits - 1


@pytest.mark.parametrize("backend", ["opencv", "numba"])
def test_photon_transfer_curve_slope_is_system_gain(backend):
    # EMVA 1288 PTC: temporal variance (from the difference of two frames) vs mean is a
    # line of slope K G with intercept (K G sigma_r)^2 + 1/12.
    cam = _flat_cam(bounds=WIDE, noise_backend=backend)
    sensor = cam.sensor
    for gain_db in (0.0, 6.0):
        means, variances = [], []
        for exposure_us in np.geomspace(300, 5_500, 8):
            cam.set(Command(exposure_us, gain_db))
            a = cam.grab().image.astype(float)
            b = cam.grab().image.astype(float)
            means.append(0.5 * (a.mean() + b.mean()))
            variances.append(np.var(a - b) / 2.0)
        means, variances = np.array(means), np.array(variances)
        ok = means < 0.9 * sensor.white_dn
        assert ok.sum() >= 5
        slope, intercept = np.polyfit(means[ok], variances[ok], 1)
        kg = sensor.system_gain(gain_db)
        assert slope == pytest.approx(kg, rel=0.03)
        assert intercept == pytest.approx((kg * sensor.read_noise_e) ** 2 + 1 / 12, abs=2.0)


def test_mean_matches_photometric_model():
    cam = _flat_cam()
    mean = _mean_at(cam, 2_000.0)
    e = 0.5 * 100.0 * PHOTONS_PER_LUX_S * cam.sensor.quantum_efficiency * 2e-3
    assert mean == pytest.approx(cam.sensor.k_dn_per_e * e, rel=0.01)


def test_doubling_exposure_doubles_signal():
    cam = _flat_cam()
    m1, m2 = _mean_at(cam, 1_500.0), _mean_at(cam, 3_000.0)
    assert m2 / m1 == pytest.approx(2.0, rel=0.01)


def test_six_db_doubles_dn():
    cam = _flat_cam()
    m0, m6 = _mean_at(cam, 1_500.0, 0.0), _mean_at(cam, 1_500.0, 20 * np.log10(2))
    assert m6 / m0 == pytest.approx(2.0, rel=0.01)


def test_saturation_at_white_and_full_well():
    cam = _flat_cam()
    assert _mean_at(cam, 100_000.0) == cam.sensor.white_dn
    # gain before the ADC: with 12 dB the ADC clips at a quarter of the well
    small = SensorModel(full_well_e=10_000, read_noise_e=0.0, bits=12)
    cam = _flat_cam(sensor=small)
    assert _mean_at(cam, 100_000.0, 12.0) == small.white_dn


def test_dark_current_adds_signal():
    dark = SensorModel(dark_current_e_s=20_000.0)
    m_dark = _mean_at(_flat_cam(level_reflectance=0.0, sensor=dark), 50_000.0)
    assert m_dark == pytest.approx(dark.k_dn_per_e * 1_000.0, rel=0.02)


def test_response_curve_applied_to_output():
    lin = _flat_cam(output_bits=8)
    gam = _flat_cam(output_bits=8, response=ResponseCurve.gamma(2.2))
    a, b = _mean_at(lin, 1_000.0) / 255, _mean_at(gam, 1_000.0) / 255
    assert b == pytest.approx(a ** (1 / 2.2), rel=0.02)


def test_latency_honoured():
    for latency in (0, 1, 2):
        cam = SimulatedCamera("static", width=32, height=32, latency_frames=latency,
                              initial=Command(5_000.0, 0.0))
        cam.grab()
        applied = cam.set(Command(8_000.0, 3.0))
        got = [cam.grab() for _ in range(4)]
        exps = [f.exposure_us for f in got]
        assert exps[:latency] == [5_000.0] * latency
        assert exps[latency:] == [8_000.0] * (4 - latency)
        assert got[-1].gain_db == applied.gain_db == 3.0


def test_frames_carry_their_settings_and_brightness_follows():
    cam = _flat_cam(latency_frames=1, output_bits=12)
    cam.set(Command(1_000.0, 0.0))
    cam.grab()
    f1 = cam.grab()
    cam.set(Command(2_000.0, 0.0))
    f2 = cam.grab()  # still old settings (latency 1)
    f3 = cam.grab()
    assert f1.exposure_us == f2.exposure_us == 1_000.0 and f3.exposure_us == 2_000.0
    assert f3.image.mean() / f2.image.mean() == pytest.approx(2.0, rel=0.02)


def test_clipping_and_increments():
    cam = SimulatedCamera("static", width=32, height=32)
    assert cam.set(Command(1e9, 100.0)) == Command(100_000.0, 24.0)
    assert cam.set(Command(-5.0, -3.0)) == Command(10.0, 0.0)
    assert cam.set(Command(1234.4, 3.3)).exposure_us == 1234.0
    assert cam.set(Command(float("nan"), float("inf"))) == Command(10.0, 0.0)


def test_frame_period_is_max_of_exposure_and_readout():
    cam = SimulatedCamera("static", width=32, height=32, latency_frames=0, readout_us=10_000)
    cam.set(Command(4_000.0, 0.0))
    a, b = cam.grab(), cam.grab()
    cam.set(Command(30_000.0, 0.0))
    c, d = cam.grab(), cam.grab()
    assert b.stamp_ns - a.stamp_ns == 10_000_000
    assert d.stamp_ns - c.stamp_ns == 30_000_000


@pytest.mark.parametrize("backend", ["numba", "opencv", "numpy"])
def test_deterministic_under_seed(backend):
    def run(seed):
        cam = SimulatedCamera("office", width=64, height=48, seed=seed, noise_backend=backend)
        return [cam.grab().image for _ in range(3)]
    a, b, c = run(1), run(1), run(2)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], c[0])


def test_numba_normal_draws_are_standard_normal_and_independent():
    pytest.importorskip("numba")
    scipy_stats = pytest.importorskip("scipy.stats")
    from gcac._accel import kernels
    fast = kernels("gcac.cameras._simulated_numba")
    assert fast is not None
    out = np.empty((480, 640), np.float32)
    frames = []
    for key in (1, 2, 2 ** 63 + 5):
        fast.normal(np.uint64(key), out)
        frames.append(out.copy())
    x = np.concatenate([f.ravel() for f in frames]).astype(np.float64)
    se = 1.0 / np.sqrt(x.size)
    assert abs(x.mean()) < 5 * se
    assert abs(x.var() - 1.0) < 5 * np.sqrt(2.0) * se
    for z in (1.0, 2.0, 3.0, 4.0):             # both tails, out to 4 sigma
        p = 2 * scipy_stats.norm.sf(z)
        assert abs(np.mean(np.abs(x) > z) - p) < 5 * np.sqrt(p * (1 - p) / x.size), z
    assert scipy_stats.kstest(x[::5], "norm").pvalue > 1e-3
    a = frames[0]
    for u, v in ((a[:, :-1], a[:, 1:]), (a[:-1], a[1:]), (a[:, :320], a[:, 320:]),
                 (frames[0], frames[1])):           # neighbours, the pair halves, two keys
        assert abs(np.corrcoef(u.ravel(), v.ravel())[0, 1]) < 5 / np.sqrt(u.size)
    again = np.empty_like(out)
    fast.normal_parallel(np.uint64(1), again)      # the same draws on any thread count
    np.testing.assert_array_equal(again, frames[0])
    from gcac.cameras._normal import normal
    for key in (1, 2 ** 64 - 1):                   # and from the NumPy twin
        fast.normal(np.uint64(key), out)
        np.testing.assert_array_equal(normal(np.uint64(key), np.empty_like(out)), out)


def test_noisy_frames_are_the_same_without_numba(monkeypatch):
    def frame():
        cam = SimulatedCamera("office", width=66, height=48, seed=4, output_bits=16,
                              noise_backend="numba")
        return cam.grab().image
    fast = frame()
    monkeypatch.setenv("GCAC_NO_NUMBA", "1")
    np.testing.assert_array_equal(frame(), fast)


def test_numba_noise_backend_on_an_odd_width():
    assert SimulatedCamera("office", width=64, height=48).noise_backend == "opencv"   # auto
    cam = SimulatedCamera("office", width=65, height=48, noise_backend="numba")
    quiet = SimulatedCamera("office", width=65, height=48, noise=False)
    img, ref = cam.grab().image.astype(float), quiet.grab().image.astype(float)
    assert img.shape == (48, 65)
    assert np.std(img[:, -1] - ref[:, -1]) > 0.5 * np.std(img[:, :-1] - ref[:, :-1])


def test_poisson_shot_noise_variance():
    cam = _flat_cam(shot_noise="poisson", lux=10.0)
    cam.set(Command(200.0, 12.0))  # ~200 e-
    a, b = cam.grab().image.astype(float), cam.grab().image.astype(float)
    kg = cam.sensor.system_gain(12.0)
    mu_e = 0.5 * 10 * PHOTONS_PER_LUX_S * cam.sensor.quantum_efficiency * 2e-4
    expected = kg ** 2 * (mu_e + cam.sensor.read_noise_e ** 2) + 1 / 12
    assert np.var(a - b) / 2 == pytest.approx(expected, rel=0.05)


def test_motion_blur_smooths_along_motion():
    scene = get("office")
    kw = dict(width=320, height=240, latency_frames=0, output_bits=12)
    sharp = SimulatedCamera(scene, motion_blur=False, **kw)
    blurred = SimulatedCamera(scene, motion_blur=True, **kw)
    t0, exp_s = 1.0, 0.1
    a, meta = sharp.radiance(t0, exp_s)
    b, meta_b = blurred.radiance(t0, exp_s)
    dx, dy = meta_b["blur_px"]
    assert np.hypot(dx, dy) > 2
    assert meta["homography"] == pytest.approx(meta_b["homography"])
    # gradient energy along the motion drops, the mean is kept
    u = np.array([dx, dy]) / np.hypot(dx, dy)
    ga = np.gradient(a)
    gb = np.gradient(b)
    along_a = np.mean((u[0] * ga[1] + u[1] * ga[0]) ** 2)
    along_b = np.mean((u[0] * gb[1] + u[1] * gb[0]) ** 2)
    assert along_b < 0.7 * along_a
    assert b[10:-10, 10:-10].mean() == pytest.approx(a[10:-10, 10:-10].mean(), rel=0.05)


def _doubling_blur(rad, flow, n):
    """The whole frame's doubling box blur with ``n`` taps (module docstring of
    gcac.cameras.simulated, step 2), written out with cv2.remap: the reference each band of
    the banded blur is tested against."""
    import cv2
    h, w = rad.shape
    gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    flags = {"interpolation": cv2.INTER_LINEAR, "borderMode": cv2.BORDER_REPLICATE}

    def shifted(img, c):
        return cv2.remap(img, gx + np.float32(c) * flow[0], gy + np.float32(c) * flow[1],
                         **flags)
    out, c = shifted(rad, -(n - 1) / (2.0 * n)), 1.0 / n
    while n > 1:
        out = cv2.addWeighted(out, 0.5, shifted(out, c), 0.5, 0.0)
        c, n = 2 * c, n // 2
    return out


def test_world_blur_bands_keep_the_whole_frame_blur_of_their_count():
    from gcac.cameras.simulated import BLUR_BAND_PX, _blur_along
    from gcac.scenes.world_render import FLOW_STEP, upsample_flow
    rng = np.random.default_rng(3)
    h, w = 96, 80
    rad = rng.random((h, w), dtype=np.float32)
    gh, gw = -(-h // FLOW_STEP), -(-w // FLOW_STEP)
    # per grid row: < 1 px over the first band (and the grid row after it, which its last
    # rows interpolate towards: under MIN_BLUR_PX), 3-3.8 px over the second, 7-9 px below;
    # varying along rows
    per = BLUR_BAND_PX // FLOW_STEP
    gi = np.arange(gh)[:, None]
    speed = np.where(gi <= per, 0.6, np.where(gi <= 2 * per, 3.0, 7.0))
    along = np.cos(0.02 * np.arange(gw))[None]
    coarse = np.stack([speed * along, 0.8 * speed * np.ones_like(along)]).astype(np.float32)
    out = _blur_along(rad.copy(), coarse)
    # work arrays kept from an earlier frame (here: NaN-filled) change nothing
    stale = {}
    _blur_along(rng.random((h, w), dtype=np.float32), coarse, stale)
    for value in stale.values():
        if isinstance(value, np.ndarray):
            value.fill(np.nan)
    assert np.array_equal(_blur_along(rad.copy(), coarse, stale), out)
    flow = upsample_flow(coarse, w, h)
    band = BLUR_BAND_PX
    assert np.array_equal(out[:band], rad[:band])          # < 1 px: as rendered
    for n, rows_ in ((4, slice(band, 2 * band)), (16, slice(2 * band, h))):
        ref = _doubling_blur(rad, flow, n)
        assert np.abs(ref[rows_] - rad[rows_]).max() > 0.1   # blurred
        np.testing.assert_allclose(out[rows_], ref[rows_], rtol=0, atol=1e-4)


def test_homography_is_ground_truth_motion():
    cam = SimulatedCamera("office", width=160, height=120, motion_blur=False)
    f0, f1 = cam.grab(), cam.grab()
    h01 = f1.meta["homography"] @ np.linalg.inv(f0.meta["homography"])
    x, y, zoom = f0.meta["view"]
    centre = f0.meta["homography"] @ [x, y, 1.0]
    assert centre[:2] == pytest.approx([80.0, 60.0])
    assert not np.allclose(h01, np.eye(3))  # the office camera pans


def test_light_script_changes_the_image():
    cam = SimulatedCamera("corridor", width=64, height=48, latency_frames=0)
    cam.set(Command(2_000.0, 0.0))
    on = cam.radiance(1.0, 0.002)[0].mean()
    off = cam.radiance(5.0, 0.002)[0].mean()   # lights at 10 % from 3 s to 7 s
    assert off == pytest.approx(0.1 * on, rel=0.02)


def test_bad_arguments():
    with pytest.raises(ValueError, match="output_bits"):
        SimulatedCamera("static", output_bits=9)
    with pytest.raises(ValueError, match="width"):
        SimulatedCamera("static", width=4)
    with pytest.raises(ValueError, match="latency_frames"):
        SimulatedCamera("static", latency_frames=-1)
    with pytest.raises(ValueError, match="unknown scene"):
        SimulatedCamera("nowhere")
    cam = SimulatedCamera("static", width=32, height=32)
    with cam:
        cam.grab()
    with pytest.raises(CameraError):
        cam.grab()
