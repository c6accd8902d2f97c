"""Bad files for every loader: corrupt, truncated, wrong shape, wrong encoding, empty,
missing, a directory. Each must raise ValueError or an OSError subclass
(FileNotFoundError, IsADirectoryError) whose message names the file, never anything
else (a UnicodeDecodeError without the path, an IndexError, a crash)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gcac.cli.calibrate import read_list
from gcac.config import Config
from gcac.gp import load_hyperparams, load_metric_grid
from gcac.response import ResponseCurve, load_curve, save_curve
from gcac.response.io import load_dorf, load_emor, load_gfunc, load_pcalib
from gcac.scenes import from_file, load_hdr

LATIN1 = "exposure,intensity\n0,0\n0.5,0.7\n1,1 caf\xe9\n".encode("latin-1")
BINARY = bytes(range(256)) * 4

def _good_files(tmp: Path) -> dict:
    """Valid example files (their truncations and corruptions are the bad inputs)."""
    curve = ResponseCurve.gamma(2.2, n=32)
    save_curve(curve, tmp / "good.json")
    save_curve(curve, tmp / "good.csv")
    out = {
        "curve_json": (tmp / "good.json").read_bytes(),
        "curve_csv": (tmp / "good.csv").read_bytes(),
        "pcalib": (" ".join(str(v) for v in np.linspace(0, 255, 256)) + "\n").encode(),
        "gfunc": ("\n".join(str(v) for v in np.linspace(-5, 0.5, 256)) + "\n").encode(),
        "emor": ("E =\n" + " ".join(str(v) for v in np.linspace(0, 1, 8)) + "\nf0 =\n"
                 + " ".join(str(v) for v in np.linspace(0, 1, 8) ** 0.5) + "\nh(1)=\n"
                 + " ".join("0.01" for _ in range(8)) + "\n").encode(),
        "grid": "\n".join(",".join(f"{(i + j) / 10:.2f}" for j in range(5))
                          for i in range(4)).encode() + b"\n",
        "hyper": json.dumps({"length_scales": [0.3, 0.3], "signal_var": 1.0,
                             "noise_var": 0.01}).encode(),
        "config": json.dumps({"controller": "GT", "exposure_time": 5000}).encode(),
        "list": b"a.png 1000\nb.png 2000\n",
        "hdr": (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 2\n"
                + bytes([128, 128, 128, 129]) * 4),
    }
    return out


LOADERS = {
    "curve_json": (lambda p: load_curve(p), ".json"),
    "curve_csv": (lambda p: load_curve(p), ".csv"),
    "pcalib": (lambda p: load_pcalib(p), ".txt"),
    "gfunc": (lambda p: load_gfunc(p), ".txt"),
    "emor": (lambda p: load_emor(p), ".txt"),
    "dorf": (lambda p: load_dorf(p), ".txt"),
    "grid": (lambda p: load_metric_grid(p), ".csv"),
    "hyper": (lambda p: load_hyperparams(p), ".json"),
    "config": (lambda p: Config.from_file(p), ".json"),
    "list": (lambda p: read_list(p), ".txt"),
    "hdr": (lambda p: load_hdr(p), ".hdr"),
    "hdr_scene": (lambda p: from_file(p), ".hdr"),
}


def _bad_variants(name: str, good: bytes | None) -> dict:
    """name of the defect -> file bytes."""
    out = {"empty": b"", "binary": BINARY, "latin1": LATIN1,
           "whitespace": b"   \n\t\n", "nan": b"nan nan nan nan\nnan,nan\n"}
    if good:
        out["truncated"] = good[: max(1, len(good) // 3)]
        out["truncated_end"] = good[:-7] if len(good) > 8 else good[:1]
        out["corrupt"] = good.replace(b"0", b"x", 3).replace(b"1", b"\xff", 2)
        if out["corrupt"] == good:      # no 0 or 1 to replace (the .hdr): damage the middle
            mid = len(good) // 2
            out["corrupt"] = good[:mid] + b"\xff\x00x" + good[mid + 3:]
        out["utf16"] = good.decode("latin-1").encode("utf-16")
    return out


def _cases():
    for name in LOADERS:
        for defect in ("empty", "binary", "latin1", "whitespace", "nan", "truncated",
                       "truncated_end", "corrupt", "utf16"):
            yield name, defect


def _check_error(exc: BaseException, path: Path) -> None:
    assert isinstance(exc, (ValueError, OSError)), f"{type(exc).__name__}: {exc}"
    assert path.name in str(exc), f"the message does not name the file: {exc}"
    assert str(exc).strip() != str(path), "the message must also say what is wrong"


@pytest.mark.parametrize("name, defect", list(_cases()))
def test_bad_file_gives_a_clear_error(tmp_path, name, defect):
    good = _good_files(tmp_path).get(name if not name.startswith("hdr") else "hdr")
    if name == "dorf":
        good = None
    variants = _bad_variants(name, good)
    if defect not in variants:
        pytest.skip(f"no valid {name} example to {defect}")
    loader, suffix = LOADERS[name]
    path = tmp_path / f"bad_{name}_{defect}{suffix}"
    path.write_bytes(variants[defect])
    try:
        loader(path)
    except Exception as exc:  # noqa: BLE001 - the type is what is tested
        _check_error(exc, path)
    else:
        # a truncated list of numbers is still a valid, shorter file (these formats carry no
        # length): exactly these load, and what they load is the file's own prefix
        assert (name, defect) in LOADS_SHORTER, f"{name}: {defect} file loaded without an error"
        _check_prefix(name, loader(path), loader(tmp_path / _write_good(tmp_path, name, good)),
                      cut=not variants[defect].endswith(b"\n"))


#: the defects that still make a valid (shorter) file of their format
LOADS_SHORTER = {("curve_csv", "truncated"), ("pcalib", "truncated"),
                 ("pcalib", "truncated_end"), ("gfunc", "truncated"),
                 ("gfunc", "truncated_end"), ("list", "truncated")}


def _write_good(tmp: Path, name: str, good: bytes) -> str:
    fname = f"good_{name}{LOADERS[name][1]}"
    (tmp / fname).write_bytes(good)
    return fname


def _check_prefix(name, got, full, cut: bool) -> None:
    """What a truncated file loaded is a usable, shorter version of the full file's.
    ``cut``: the file ends inside a line, whose number may be cut short ("a.png 1" of
    "a.png 1000" loads 1 us: no format here has a length to tell; known, not fixed)."""
    if name == "list":
        paths, exposures = got
        assert 1 <= len(paths) < len(full[0])
        assert [p.name for p in paths] == [p.name for p in full[0][:len(paths)]]
        whole = len(exposures) - cut
        assert list(exposures[:whole]) == list(full[1][:whole])
        assert all(e > 0 for e in exposures)
        return
    assert isinstance(got, ResponseCurve)
    x, y = got.exposure, got.intensity
    assert 2 <= x.size < full.exposure.size, (name, x.size, full.exposure.size)
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(y))
    assert np.all(np.diff(y) >= 0) and y.min() >= 0 and y.max() <= 1
    if name == "curve_csv":      # explicit (exposure, intensity) rows: the first ones, unchanged
        np.testing.assert_allclose(x, full.exposure[:x.size])
        np.testing.assert_allclose(y, full.intensity[:y.size])


@pytest.mark.parametrize("name", list(LOADERS))
def test_missing_file_and_directory(tmp_path, name):
    loader, suffix = LOADERS[name]
    missing = tmp_path / f"nothing_here{suffix}"
    with pytest.raises(FileNotFoundError) as info:
        loader(missing)
    _check_error(info.value, missing)
    folder = tmp_path / f"a_folder{suffix}"
    folder.mkdir()
    with pytest.raises((ValueError, OSError)) as info:
        loader(folder)
    _check_error(info.value, folder)


@pytest.mark.parametrize("name", ["curve_json", "curve_csv", "pcalib", "gfunc", "grid",
                                  "hyper", "config", "list", "hdr"])
def test_good_examples_load(tmp_path, name):
    """The valid examples the bad files are made from do load (so the tests above test
    the defect, not a broken example)."""
    good = _good_files(tmp_path)[name]
    loader, suffix = LOADERS[name]
    path = tmp_path / f"good_{name}{suffix}"
    path.write_bytes(good)
    loader(path)


def test_wrong_shapes(tmp_path):
    cases = {
        "grid_1x1.csv": (LOADERS["grid"][0], b"0.5\n"),
        "grid_ragged.csv": (LOADERS["grid"][0], b"1,2,3\n4,5\n"),
        "hyper_list.json": (LOADERS["hyper"][0], b"[1, 2, 3]"),
        "hyper_keys.json": (LOADERS["hyper"][0], b'{"length_scales": [0.1]}'),
        "config_list.json": (LOADERS["config"][0], b"[1, 2]"),
        "config_key.json": (LOADERS["config"][0], b'{"exposure": 5}'),
        "curve_flat.json": (LOADERS["curve_json"][0], json.dumps(
            {"format": "gcac-response-curve", "version": 1, "exposure": [0, 1],
             "intensity": [0.5, 0.5]}).encode()),
        "curve_short.json": (LOADERS["curve_json"][0], json.dumps(
            {"format": "gcac-response-curve", "version": 1, "exposure": [0, 0.5, 1],
             "intensity": [0, 1]}).encode()),
        "pcalib_one.txt": (LOADERS["pcalib"][0], b"7\n"),
        "pcalib_down.txt": (LOADERS["pcalib"][0], b"0 5 3 4 255\n"),
        "list_one_col.txt": (LOADERS["list"][0], b"a.png\n"),
        "list_bad_exp.txt": (LOADERS["list"][0], b"a.png -5\n"),
        "hdr_size.hdr": (LOADERS["hdr"][0], b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"
                                            b"-Y 200 +X 300\n" + bytes(16)),
        "hdr_header.hdr": (LOADERS["hdr"][0], b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"
                                              b"Y 2 X 2\n" + bytes(16)),
    }
    for fname, (loader, data) in cases.items():
        path = tmp_path / fname
        path.write_bytes(data)
        with pytest.raises((ValueError, OSError)) as info:
            loader(path)
            raise AssertionError(f"{fname} loaded without an error")
        _check_error(info.value, path)


def test_hdr_header_lines_in_any_order(tmp_path):
    """Radiance allows header lines in any order; OpenCV wants ``#?`` first (memorial.hdr)."""
    pixels = bytes([128, 64, 32, 129]) * 4
    plain = tmp_path / "plain.hdr"
    plain.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 2\n" + pixels)
    moved = tmp_path / "moved.hdr"
    moved.write_bytes(b"VIEW= -vtv -vh 90\n#?RADIANCE\nEXPOSURE=1\nFORMAT=32-bit_rle_rgbe\n\n"
                      b"-Y 2 +X 2\n" + pixels)
    assert np.array_equal(load_hdr(moved), load_hdr(plain))
    nomagic = tmp_path / "nomagic.hdr"
    nomagic.write_bytes(b"VIEW= -vtv\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 2\n" + pixels)
    with pytest.raises(ValueError, match="#\\?RADIANCE"):
        load_hdr(nomagic)
