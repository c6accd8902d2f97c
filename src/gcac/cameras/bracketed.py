"""A camera emulated from a real bracketed data set (as Gamache et al. 2024 do with BorealHDR).

The data set holds, at each time step, the same view captured at several exposures
(brackets). For a requested exposure ``t`` (and gain ``g``) at time step ``i`` the
emulator takes the nearest *suitable* bracket ``(t_b, I_b)`` of that step and renders it
through the data set's response curve with SPEC 2's lookup synthesis
(:mod:`gcac.synthesis`): ``I = f(k f^-1(I_b))``, ``k = (t / t_b) 10^(g / 20)``.

Saturation rule (SPEC 2): pixels saturated in the source stay saturated when scaling up
(``k >= 1``) and are *unknown* when scaling down (``k < 1``): they are output at white
and listed in ``Frame.meta["unknown"]``. So "nearest suitable" prefers, by
``|log k|``, the nearest bracket that is either shorter than the target or has (almost)
no saturated pixels (at most ``saturated_tolerance`` of them); only when none qualifies
(target shorter than every usable bracket) is the nearest one used regardless.

Gain: these data sets were recorded at one fixed gain, so gain is emulated as a
*digital* multiply of the irradiance before the response (the factor ``10^(g/20)`` in
``k``); it amplifies the bracket's own noise, it adds none. ``gain_db_max=0`` is not a
valid :class:`~gcac.types.Bounds` box, hence the default 0..12 dB; ask for ``gain_db=0``
to use none.

Loaders: :meth:`BracketedCamera.from_borealhdr` (``frames.csv`` + a ``pcalib`` file) and
:meth:`BracketedCamera.from_memorial` (Debevec's static stack, response fitted with
:func:`gcac.response.debevec.fit_debevec`).
"""
from __future__ import annotations

import csv
import math
from collections import deque
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

from .._files import data_dir
from .._image import check_image, to_gray
from ..response.curve import ResponseCurve
from ..synthesis import SATURATION, prepare_seed
from ..types import Bounds, Command, Frame
from .base import CameraBase, CameraDisconnected, CameraError

__all__ = ["BracketedCamera", "Bracket"]


class Bracket:
    """One real capture of a time step: ``exposure_us``, ``image``, ``stamp_ns``, ``source``."""

    __slots__ = ("exposure_us", "image", "stamp_ns", "source", "saturated_fraction")

    def __init__(self, exposure_us: float, image: np.ndarray, stamp_ns: int = 0,
                 source: str = "", *, bits: int = 8):
        if not (math.isfinite(exposure_us) and exposure_us > 0):
            raise ValueError(f"bracket exposure_us must be > 0, got {exposure_us}")
        self.exposure_us = float(exposure_us)
        self.image = to_gray(check_image(image, bits=bits, name=f"bracket {source}"))
        self.stamp_ns = int(stamp_ns)
        self.source = str(source)
        full = 255 if self.image.dtype == np.uint8 else 2 ** bits - 1
        sat = math.ceil(SATURATION * full - 1e-9)
        self.saturated_fraction = float(np.mean(self.image >= sat))


class BracketedCamera(CameraBase):
    """Emulate a camera from bracketed captures (module docstring).

    Parameters
    ----------
    steps : sequence of sequences of Bracket
        Time steps, each with its brackets (any order; exposures distinct within a step).
    response : ResponseCurve
        The data set's camera response.
    bits : int
        Significant bits of the images (8 for uint8; 12 for BorealHDR's uint16).
    latency_frames : int
        Frames between :meth:`set` and the first frame captured with it (>= 0).
    loop : bool
        Start again at the first step after the last (stamps keep increasing); otherwise
        :meth:`grab` raises :class:`~gcac.cameras.base.CameraDisconnected` at the end.
    gain_db_max : float
        Upper end of the (digital) gain range, dB (> 0).
    saturated_tolerance : float
        Fraction of saturated pixels a longer bracket may have and still be used to
        render a shorter exposure.
    initial : Command, optional
        Settings before any :meth:`set` (default: the median bracket exposure, 0 dB).
    name : str
    """

    def __init__(self, steps, *, response: ResponseCurve, bits: int, latency_frames: int = 1,
                 loop: bool = True, gain_db_max: float = 12.0, saturated_tolerance: float = 1e-3,
                 initial: Command | None = None, name: str = "bracketed"):
        if isinstance(steps, (str, Path)):
            raise ValueError(f"BracketedCamera takes time steps of Bracket objects; to open the "
                             f"data set {str(steps)!r} use BracketedCamera.open({str(steps)!r})")
        steps = [sorted(step, key=lambda b: b.exposure_us) for step in steps]
        if not steps or any(len(step) == 0 for step in steps):
            raise ValueError("a bracketed data set needs at least one time step with brackets")
        if not isinstance(response, ResponseCurve):
            raise ValueError(f"response must be a ResponseCurve, got {type(response).__name__}")
        if not isinstance(latency_frames, (int, np.integer)) or latency_frames < 0:
            raise ValueError(f"latency_frames must be an integer >= 0, got {latency_frames!r}")
        shapes = {b.image.shape for step in steps for b in step}
        if len(shapes) != 1:
            raise ValueError(f"all brackets must have one size, got {sorted(shapes)}")
        exposures = [b.exposure_us for step in steps for b in step]
        self.steps = steps
        self.response = response
        self.bits = int(bits)
        self.latency_frames = int(latency_frames)
        self.loop = bool(loop)
        self.saturated_tolerance = float(saturated_tolerance)
        self.name = name
        self._bounds = Bounds(min(exposures), max(exposures), 0.0, float(gain_db_max))
        med = float(np.median(exposures))
        self._current = self._bounds.clip(initial or Command(med, 0.0))
        self._pending: deque[tuple[int, Command]] = deque()
        self._index = 0
        self._closed = False
        stamps = [step[0].stamp_ns for step in steps]
        period = int(np.median(np.diff(stamps))) if len(stamps) > 1 else 0
        # a camera starts no frame before the last one's exposure ended: the loop's frames
        # are at least the longest exposure apart (a still stack, one time step, has no
        # period of its own; an image-motion rate over 1 ns would be absurd)
        self._cycle_ns = (stamps[-1] - stamps[0]) + max(period, int(max(exposures) * 1e3), 1)
        self._full = 255 if self.bits == 8 else 2 ** self.bits - 1

    # -- loaders -------------------------------------------------------------------------
    @classmethod
    def open(cls, name, **kwargs):
        """``"borealhdr"`` / ``"memorial"`` from the shared data folder beside the project
        (``$GCAC_DATA`` or ``../shared/data``), or a folder path (a BorealHDR-style folder with frames.csv,
        or a memorial-style folder with memorial.hdr_image_list.txt)."""
        data = data_dir()
        folder = data / name if str(name) in ("borealhdr", "memorial") else Path(name)
        if (folder / "memorial.hdr_image_list.txt").is_file():
            return cls.from_memorial(folder, **kwargs)
        if (folder / "frames.csv").is_file():
            return cls.from_borealhdr(folder, **kwargs)
        raise ValueError(f"no bracketed data set at {folder}; accepted: 'borealhdr', "
                         "'memorial' or a folder with frames.csv or "
                         "memorial.hdr_image_list.txt")

    @classmethod
    def from_borealhdr(cls, folder, *, pcalib: str = "pcalib_inside1.txt", **kwargs):
        """Load a BorealHDR sample: ``frames.csv`` (timestamp_ns, exposure_us, file) with
        uint16 PNGs of 12-bit values, and the ``pcalib`` inverse response in ``folder``.

        A new time step starts whenever an exposure repeats (the camera cycles its
        brackets). Raises FileNotFoundError / ValueError on missing or bad files.
        """
        from ..response.io import load_pcalib
        folder = Path(folder)
        table = folder / "frames.csv"
        if not table.is_file():
            raise FileNotFoundError(f"{table} does not exist (a BorealHDR sample folder has "
                                    "frames.csv, frames/ and a pcalib file)")
        curve = load_pcalib(folder / pcalib)
        steps: list[list[Bracket]] = [[]]
        with open(table, newline="") as fh:
            rows = list(csv.DictReader(fh))
        need = {"timestamp_ns", "exposure_us", "file"}
        if not rows or not need <= set(rows[0]):
            raise ValueError(f"{table} must have columns {sorted(need)}")
        for row in rows:
            path = folder / row["file"]
            img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if img is None:
                raise ValueError(f"cannot read bracket image {path}")
            exp = float(row["exposure_us"])
            if any(b.exposure_us == exp for b in steps[-1]):
                steps.append([])
            steps[-1].append(Bracket(exp, img, int(row["timestamp_ns"]), row["file"], bits=12))
        kwargs.setdefault("name", "borealhdr")
        return cls(steps, response=curve, bits=12, **kwargs)

    @classmethod
    def from_memorial(cls, folder, *, response: ResponseCurve | None = None, **kwargs):
        """Load Debevec's memorial stack (one static time step, 16 brackets, 8-bit): the
        shutter times of ``memorial.hdr_image_list.txt`` (the list names ``.ppm``, the
        files are ``.png``). Pure-blue border pixels are excluded from the response fit
        (default: :func:`gcac.response.debevec.fit_debevec` on the stack)."""
        folder = Path(folder)
        listing = folder / "memorial.hdr_image_list.txt"
        if not listing.is_file():
            raise FileNotFoundError(f"{listing} does not exist")
        brackets, colour = [], []
        for line in listing.read_text().splitlines():
            parts = line.split()
            if len(parts) != 2 or line.startswith("#"):
                continue
            path = (folder / parts[0]).with_suffix(".png")
            img = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if img is None:
                raise ValueError(f"cannot read bracket image {path}")
            colour.append(img)
            exp_us = float(Fraction(parts[1])) * 1e6
            brackets.append(Bracket(exp_us, img, 0, path.name, bits=8))
        if not brackets:
            raise ValueError(f"{listing} lists no images")
        if response is None:
            from ..response.debevec import fit_debevec
            blue = np.stack([(c[..., 0] == 255) & (c[..., 1] == 0) & (c[..., 2] == 0)
                             for c in colour])
            response = fit_debevec([b.image for b in brackets],
                                   [b.exposure_us for b in brackets], bits=8, mask=~blue)
        kwargs.setdefault("name", "memorial")
        return cls([brackets], response=response, bits=8, **kwargs)

    # -- the Camera protocol -------------------------------------------------------------
    @property
    def bounds(self) -> Bounds:
        """Exposure from the shortest to the longest bracket; digital gain 0..gain_db_max."""
        return self._bounds

    def set(self, command: Command) -> Command:
        """Request settings (clipped to :attr:`bounds`); applied ``latency_frames`` late."""
        self._check_open()
        applied = self._bounds.clip(command)
        self._pending.append((self._index + self.latency_frames, applied))
        return applied

    def grab(self) -> Frame:
        """The next time step rendered at the settings in force."""
        self._check_open()
        n = len(self.steps)
        if not self.loop and self._index >= n:
            raise CameraDisconnected(f"{self.name}: end of the data set ({n} time steps)")
        while self._pending and self._pending[0][0] <= self._index:
            self._current = self._pending.popleft()[1]
        cmd = self._current
        step = self._index % n
        image, unknown, src = self.render(step, cmd.exposure_us, cmd.gain_db)
        meta = {"step": step, "source_exposure_us": src.exposure_us, "source": src.source,
                "unknown": unknown, "k": cmd.exposure_us / src.exposure_us
                * 10 ** (cmd.gain_db / 20), "frame_index": self._index}
        stamp = src.stamp_ns + (self._index // n) * self._cycle_ns
        self._index += 1
        return Frame(image=image, exposure_us=cmd.exposure_us, gain_db=cmd.gain_db,
                     stamp_ns=stamp, bits=self.bits, meta=meta)

    def close(self) -> None:
        """Further :meth:`set` / :meth:`grab` raise CameraError."""
        self._closed = True

    # -- emulation -----------------------------------------------------------------------
    def choose(self, step: int, exposure_us: float, gain_db: float = 0.0, *,
               exclude=()) -> Bracket:
        """The bracket of ``step`` used for the target (module docstring); brackets whose
        exposure is in ``exclude`` are skipped (to test rendering from a neighbour)."""
        gain = 10 ** (gain_db / 20)
        cands = [b for b in self.steps[step] if b.exposure_us not in exclude]
        if not cands:
            raise ValueError(f"no bracket left at step {step} after excluding {exclude}")

        def dist(b):
            return abs(math.log(exposure_us * gain / b.exposure_us))

        ok = [b for b in cands if exposure_us * gain >= b.exposure_us * (1 - 1e-9)
              or b.saturated_fraction <= self.saturated_tolerance]
        return min(ok or cands, key=dist)

    def render(self, step: int, exposure_us: float, gain_db: float = 0.0, *, exclude=()):
        """Emulated capture of time step ``step`` at ``(exposure_us, gain_db)``.

        Returns
        -------
        image : ndarray of shape (H, W)
            uint8 (8-bit data) or uint16 holding ``bits``-bit values.
        unknown : ndarray of shape (H, W), bool, or None
            Source-saturated pixels when scaling down (output at white).
        source : Bracket
            The bracket rendered from.
        """
        if not 0 <= step < len(self.steps):
            raise ValueError(f"step must be in 0..{len(self.steps) - 1}, got {step}")
        if not (math.isfinite(exposure_us) and exposure_us > 0 and math.isfinite(gain_db)):
            raise ValueError(f"exposure_us must be > 0 and gain_db finite, got "
                             f"{exposure_us}, {gain_db}")
        src = self.choose(step, exposure_us, gain_db, exclude=exclude)
        k = exposure_us / src.exposure_us * 10 ** (gain_db / 20)
        if abs(k - 1.0) < 1e-9:
            return src.image.copy(), None, src
        seed = prepare_seed(src.image, self.response, bits=self.bits, max_side=None)
        table = np.rint(seed.table(k).astype(np.float64) * self._full)
        table = table.astype(np.uint8 if self.bits == 8 else np.uint16)
        image = cv2.LUT(src.image, table) if self.bits == 8 else table.take(src.image)
        unknown = seed.saturated.copy() if (k < 1 and seed.saturated.any()) else None
        return image, unknown, src

    def _check_open(self) -> None:
        if self._closed:
            raise CameraError(f"{self.name}: the camera is closed")
