"""A DBoW2 vocabulary for ORB-SLAM3, trained here from images: :func:`train_vocabulary`.

ORB-SLAM3 needs a bag-of-words vocabulary over binary ORB descriptors (its ``ORBvoc.txt``,
a 139 MB download). Where that file is not at hand, :func:`train_vocabulary` builds one in
the same text format from image folders: ORB descriptors (OpenCV's ORB: the same 256-bit
rBRIEF pattern ORB-SLAM's extractor uses, FAST 20, 8 levels, scale 1.2) clustered by
**hierarchical k-majority** (k-means in Hamming space: k-means++ seeding, assignment by
Hamming distance, centres by bitwise majority), ``k`` children per node, ``levels`` deep,
with **TF-IDF** weights on the leaves, ``log(N / n_i)`` for ``N`` training views and ``n_i``
the views holding word ``i`` (DBoW2's ``TF_IDF`` weighting, ``L1_NORM`` scoring).

The text format (DBoW2's ``loadFromTextFile``, as ORB-SLAM3 reads it): a header line
``k L scoring weighting`` (``0 0``: L1 norm, TF-IDF), then one line per node but the root
in creation order, ``parent is_leaf d0 .. d31 weight`` (the descriptor as 32 byte values).
The reader loops to the end of the file, so the file must NOT end with a newline: an empty
last line becomes a bogus node. :func:`write_text` writes it that way.

:func:`vocabulary_for_bench` picks the file the ORB-SLAM3 judge uses: an explicit path, else
``$PYORBSLAM3_VOCAB`` (e.g. ORB-SLAM3's own ``ORBvoc.txt``), else a vocabulary trained from
the real images once per machine and cached (``~/.cache/gcac/``, keyed by the images'
hashes, k and L; k=10, L=5: why: decisions/090-vocabulary-depth.md).
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import data_dir

__all__ = ["Vocabulary", "cluster", "image_files", "load_gray8", "views", "orb_descriptors",
           "write_text", "read_text", "train_vocabulary", "vocabulary_for_bench",
           "cache_dir", "IMAGE_SUFFIXES", "DEFAULT_FOLDERS"]

#: Image files the trainer reads.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".pgm", ".ppm", ".tif", ".tiff", ".bmp", ".hdr")
#: Default training folders, relative to the real-data folder (``../shared/data``).
DEFAULT_FOLDERS = ("memorial", "borealhdr/frames", "textures", "hdri")
#: Descriptor bytes (256-bit ORB).
DESCRIPTOR_BYTES = 32
#: Version of the training recipe (part of the cache key).
RECIPE = 1
_VIEW_W, _VIEW_H = 640, 480


@dataclass(frozen=True)
class Vocabulary:
    """A vocabulary tree, node 0 the root.

    Attributes
    ----------
    k, levels : int
        Branching factor and depth.
    parent : ndarray of shape (n,), int
        Parent of each node (-1 for the root); parents come before their children.
    is_leaf : ndarray of shape (n,), bool
    descriptor : ndarray of shape (n, 32), uint8
        Cluster centre of each node (the root's is zeros).
    weight : ndarray of shape (n,), float
        IDF weight of the leaves (0 on inner nodes).
    """

    k: int
    levels: int
    parent: np.ndarray
    is_leaf: np.ndarray
    descriptor: np.ndarray
    weight: np.ndarray

    @property
    def words(self) -> int:
        """Number of leaves."""
        return int(self.is_leaf.sum())

    def transform(self, descriptors) -> np.ndarray:
        """Word (leaf node) id of each descriptor, descending by least Hamming distance.

        Parameters
        ----------
        descriptors : ndarray of shape (m, 32), uint8

        Returns
        -------
        ndarray of shape (m,), int
            Node ids of the leaves reached (as DBoW2's ``transform`` descends).
        """
        d = _check_descriptors(descriptors)
        children: dict = {}
        for node, p in enumerate(self.parent[1:], start=1):
            children.setdefault(int(p), []).append(node)
        out = np.empty(len(d), dtype=np.int64)
        for i, row in enumerate(d):
            node = 0
            while node in children:
                kids = np.array(children[node])
                dist = np.bitwise_count(self.descriptor[kids] ^ row).sum(axis=1)
                node = int(kids[np.argmin(dist)])
            out[i] = node
        return out


def _check_descriptors(descriptors) -> np.ndarray:
    d = np.asarray(descriptors)
    if d.ndim != 2 or d.shape[1] != DESCRIPTOR_BYTES or d.dtype != np.uint8:
        raise ValueError(f"descriptors must be an (n, {DESCRIPTOR_BYTES}) uint8 array, got "
                         f"shape {d.shape} dtype {d.dtype}")
    return np.ascontiguousarray(d)


def _hamming(d: np.ndarray, centre: np.ndarray) -> np.ndarray:
    return np.bitwise_count(d ^ centre).sum(axis=1, dtype=np.int64)


def _majority(d: np.ndarray) -> np.ndarray:
    """Bitwise strict majority of the rows of ``d`` (a k-majority centre)."""
    counts = np.unpackbits(d, axis=1).sum(axis=0, dtype=np.int64)
    return np.packbits(2 * counts > len(d))


def _kmeans_step(d: np.ndarray, k: int, rng, max_iter: int) -> list:
    """One node's k-majority clustering: a list of index arrays (non-empty clusters)."""
    n = len(d)
    # k-means++ seeding in Hamming space (DBoW2's initiateClustersKMpp)
    centres = [d[rng.integers(n)]]
    dmin = _hamming(d, centres[0]).astype(float)
    while len(centres) < k:
        total = float(np.sum(dmin ** 2))
        if total == 0.0:           # fewer distinct descriptors than k
            break
        centres.append(d[rng.choice(n, p=dmin ** 2 / total)])
        dmin = np.minimum(dmin, _hamming(d, centres[-1]))
    c = np.array(centres)
    labels = None
    for _ in range(max_iter):
        dist = np.stack([_hamming(d, ci) for ci in c], axis=1)
        new = np.argmin(dist, axis=1)
        if labels is not None and np.array_equal(new, labels):
            break
        labels = new
        c = np.array([_majority(d[labels == j]) if np.any(labels == j) else c[j]
                      for j in range(len(c))])
    groups = [np.flatnonzero(labels == j) for j in range(len(c))]
    return [(c[j], g) for j, g in enumerate(groups) if g.size]


def _check_shape(k, levels) -> None:
    """k in 2..20 and levels in 1..10 (what ORB-SLAM3's loader accepts)."""
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 2 <= k <= 20:
        raise ValueError(f"k must be an integer in 2..20, got {k!r}")
    if (isinstance(levels, bool) or not isinstance(levels, (int, np.integer))
            or not 1 <= levels <= 10):
        raise ValueError(f"levels must be an integer in 1..10, got {levels!r}")


def cluster(descriptors, image_ids, *, k: int = 10, levels: int = 5, seed: int = 0,
            max_iter: int = 20) -> Vocabulary:
    """Build the vocabulary tree by hierarchical k-majority, with IDF leaf weights.

    Parameters
    ----------
    descriptors : ndarray of shape (n, 32), uint8
        Training ORB descriptors.
    image_ids : ndarray of shape (n,), int
        Training view of each descriptor (for the IDF weights).
    k : int
        Branching factor, 2..20 (ORB-SLAM's loader accepts up to 20).
    levels : int
        Depth, 1..10.
    seed : int
        Seed of the k-means++ draws.
    max_iter : int
        Cap on assignment rounds per node (a node stops earlier when no label changes).

    Returns
    -------
    Vocabulary
        Nodes in breadth-first order. A node of at most ``k`` descriptors gets one child per
        descriptor (as DBoW2 does); a cluster of one descriptor is a leaf.
    """
    d = _check_descriptors(descriptors)
    ids = np.asarray(image_ids).astype(np.int64).ravel()
    if ids.shape != (len(d),):
        raise ValueError(f"image_ids must have one entry per descriptor ({len(d)}), "
                         f"got shape {np.shape(image_ids)}")
    _check_shape(k, levels)
    if len(d) == 0:
        raise ValueError("no descriptors to train on")
    rng = np.random.default_rng(seed)
    parent, leaf, desc, members = [-1], [False], [np.zeros(DESCRIPTOR_BYTES, np.uint8)], [None]
    queue = [(0, np.arange(len(d)), 1)]        # (node, its descriptors, level of children)
    head = 0
    while head < len(queue):
        node, idx, level = queue[head]
        head += 1
        sub = d[idx]
        if len(idx) <= k:
            kids = [(sub[j], idx[j:j + 1]) for j in range(len(idx))]
        else:
            kids = [(centre, idx[g]) for centre, g in _kmeans_step(sub, k, rng, max_iter)]
        for centre, group in kids:
            child = len(parent)
            parent.append(node)
            desc.append(centre)
            is_leaf = level >= levels or len(group) == 1 or len(kids) == 1
            leaf.append(is_leaf)
            members.append(group if is_leaf else None)
            if not is_leaf:
                queue.append((child, group, level + 1))
    n_views = max(1, len(np.unique(ids)))
    weight = np.zeros(len(parent))
    for node, group in enumerate(members):
        if group is not None:
            weight[node] = np.log(n_views / len(np.unique(ids[group])))
    return Vocabulary(int(k), int(levels), np.array(parent), np.array(leaf),
                      np.array(desc, dtype=np.uint8), weight)


def write_text(vocab: Vocabulary, path) -> Path:
    """Write ``vocab`` in DBoW2's text format, with no newline after the last node.

    Returns
    -------
    Path
    """
    path = Path(path)
    lines = [f"{vocab.k} {vocab.levels} 0 0"]
    for node in range(1, len(vocab.parent)):
        d = " ".join(str(int(b)) for b in vocab.descriptor[node])
        lines.append(f"{int(vocab.parent[node])} {int(vocab.is_leaf[node])} {d} "
                     f"{float(vocab.weight[node]):.6g}")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.part")     # atomic, per process
    tmp.write_text("\n".join(lines))           # no trailing newline: see the module docstring
    os.replace(tmp, path)
    return path


def read_text(path) -> Vocabulary:
    """Read a DBoW2 text vocabulary (the inverse of :func:`write_text`).

    Raises
    ------
    ValueError
        A malformed header or node line (the message names the line).
    """
    path = Path(path)
    text = path.read_text()
    rows = text.split("\n")
    head = rows[0].split()
    if len(head) != 4:
        raise ValueError(f"{path}: first line must be 'k L scoring weighting', got {rows[0]!r}")
    k, levels = int(head[0]), int(head[1])
    parent, leaf, desc, weight = [-1], [False], [np.zeros(DESCRIPTOR_BYTES, np.uint8)], [0.0]
    for n, row in enumerate(rows[1:], start=2):
        f = row.split()
        if len(f) != DESCRIPTOR_BYTES + 3:
            raise ValueError(f"{path}: line {n} has {len(f)} fields, a node has "
                             f"{DESCRIPTOR_BYTES + 3} (parent, is_leaf, 32 bytes, weight)"
                             + (" (an empty line: ORB-SLAM3 would read a bogus node)"
                                if not f else ""))
        p = int(f[0])
        if not 0 <= p < len(parent):
            raise ValueError(f"{path}: line {n}: parent {p} is not an earlier node")
        parent.append(p)
        leaf.append(bool(int(f[1])))
        desc.append(np.array([int(x) for x in f[2:-1]], dtype=np.uint8))
        weight.append(float(f[-1]))
    return Vocabulary(k, levels, np.array(parent), np.array(leaf),
                      np.array(desc, dtype=np.uint8), np.array(weight))


# ----------------------------------------------------------------------------- images

def image_files(folders) -> list[Path]:
    """Image files (:data:`IMAGE_SUFFIXES`) under ``folders``, recursively, sorted.

    Raises
    ------
    FileNotFoundError
        A folder does not exist.
    """
    out = []
    for folder in folders:
        folder = Path(folder)
        if not folder.exists():
            raise FileNotFoundError(f"image folder not found: {folder}")
        files = [folder] if folder.is_file() else folder.rglob("*")
        out += [p for p in files if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES]
    return sorted(set(out))


def load_gray8(path) -> np.ndarray | None:
    """An image file as 8-bit grey: 16-bit and float (HDR) images are scaled from their
    1st-99th percentile range (float ones through a 1/2.2 gamma). None when unreadable."""
    import cv2
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        return None
    if img.ndim == 3:
        img = img[..., :3].astype(np.float32) @ np.array([0.114, 0.587, 0.299], np.float32)
    img = np.asarray(img, dtype=np.float32)
    if Path(path).suffix.lower() == ".hdr":
        img = np.power(np.maximum(img, 0) / max(float(np.percentile(img, 99)), 1e-12),
                       1 / 2.2) * 255
    elif img.max() > 255:
        lo, hi = np.percentile(img, [1, 99])
        img = (img - lo) / max(hi - lo, 1e-12) * 255
    return np.clip(img, 0, 255).astype(np.uint8)


def views(image: np.ndarray) -> list[np.ndarray]:
    """640x480 tiles of ``image`` (scaled so its longer side is at most 2048 px); a smaller
    image is one view."""
    import cv2
    h, w = image.shape
    s = min(1.0, 2048 / max(h, w))
    if s < 1:
        image = cv2.resize(image, (round(w * s), round(h * s)), interpolation=cv2.INTER_AREA)
        h, w = image.shape
    if w < _VIEW_W or h < _VIEW_H:
        return [image]
    xs = np.linspace(0, w - _VIEW_W, max(1, round(w / _VIEW_W))).astype(int)
    ys = np.linspace(0, h - _VIEW_H, max(1, round(h / _VIEW_H))).astype(int)
    return [image[y:y + _VIEW_H, x:x + _VIEW_W] for y in ys for x in xs]


def orb_descriptors(image: np.ndarray, *, n_features: int = 1000) -> np.ndarray:
    """ORB descriptors of an 8-bit grey image, as ORB-SLAM's extractor is set: FAST 20,
    8 levels, scale 1.2 (shape (m, 32), uint8; (0, 32) when none)."""
    import cv2
    orb = cv2.ORB_create(nfeatures=n_features, scaleFactor=1.2, nlevels=8, fastThreshold=20)
    _, d = orb.detectAndCompute(image, None)
    return np.zeros((0, DESCRIPTOR_BYTES), np.uint8) if d is None else d


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _default_folders() -> list[Path]:
    root = data_dir()
    return [root / f for f in DEFAULT_FOLDERS if (root / f).exists()]


def train_vocabulary(out, folders=None, *, k: int = 10, levels: int = 5, seed: int = 0,
                     n_features: int = 1000, progress: bool | None = None) -> dict:
    """Train a vocabulary from the images under ``folders`` and write it to ``out``.

    Writes ``out`` (DBoW2 text) and ``out`` + ``.json``: k, L, seed, descriptors and views,
    the images used with their SHA-256 and the images skipped as unreadable.

    Parameters
    ----------
    out : str or Path
    folders : sequence of path, optional
        Image folders or files (default: :data:`DEFAULT_FOLDERS` of ``../shared/data``).
    k, levels, seed :
        As :func:`cluster`.
    n_features : int
        ORB features per view.
    progress : bool or None
        Progress bar over the images (None: when stderr is a terminal).

    Returns
    -------
    dict
        The record written to the JSON file.
    """
    from .._progress import Progress
    _check_shape(k, levels)
    folders = _default_folders() if folders is None else [Path(f) for f in folders]
    files = image_files(folders)
    if not files:
        raise FileNotFoundError("no images to train a vocabulary on in "
                                + ", ".join(map(str, folders)) + " (give image folders)")
    t0 = time.perf_counter()
    descs, ids, used, skipped = [], [], [], []
    with Progress(len(files), "vocab: ORB", enabled=progress) as bar:
        for path in files:
            img = load_gray8(path)
            bar.update(1, status=path.name)
            if img is None:
                skipped.append(str(path))
                continue
            used.append({"path": str(path), "sha256": _sha256(path)})
            for v in views(img):
                d = orb_descriptors(v, n_features=n_features)
                if len(d):
                    ids.append(np.full(len(d), len(descs)))
                    descs.append(d)
    if not descs:
        raise ValueError("the images gave no ORB descriptors")
    t1 = time.perf_counter()
    vocab = cluster(np.concatenate(descs), np.concatenate(ids), k=k, levels=levels, seed=seed)
    out = write_text(vocab, out)
    record = {"k": int(k), "levels": int(levels), "seed": int(seed), "recipe": RECIPE,
              "n_features": int(n_features), "views": len(descs),
              "descriptors": int(sum(len(d) for d in descs)), "nodes": int(len(vocab.parent)),
              "words": vocab.words, "orb_s": round(t1 - t0, 2),
              "cluster_s": round(time.perf_counter() - t1, 2),
              "images": used, "skipped": skipped}
    Path(str(out) + ".json").write_text(json.dumps(record, indent=1))
    return record


def cache_dir() -> Path:
    """``$GCAC_CACHE`` or ``$XDG_CACHE_HOME/gcac`` (default ``~/.cache/gcac``)."""
    env = os.environ.get("GCAC_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "gcac"


def _cache_key(files, k: int, levels: int) -> str:
    """Hash of the recipe, k, L and every image's SHA-256 (~1 s for the real images)."""
    h = hashlib.sha256(f"{RECIPE} {k} {levels}".encode())
    for f in files:
        h.update(_sha256(f).encode())
    return h.hexdigest()[:12]


def vocabulary_for_bench(path=None, *, k: int = 10, levels: int = 5, folders=None,
                         progress: bool | None = None) -> Path:
    """The vocabulary file the ORB-SLAM3 judge loads.

    ``path`` when given; else ``$PYORBSLAM3_VOCAB`` when it names a file (ORB-SLAM3's own
    ``ORBvoc.txt``); else ``cache_dir()/vocab_k{k}_L{levels}_{key}.txt``, trained from the
    real images on first use (``key``: a hash of the images' SHA-256, k and L; the JSON
    beside it lists the images).

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist, or there is no vocabulary and no image to train one.
    """
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"vocabulary not found: {path}")
        return path
    env = os.environ.get("PYORBSLAM3_VOCAB")
    if env and Path(env).is_file():
        return Path(env)
    folders = _default_folders() if folders is None else [Path(f) for f in folders]
    files = image_files(folders)
    if not files:
        raise FileNotFoundError(
            "no ORB vocabulary: give --vocab FILE (ORB-SLAM3's ORBvoc.txt), set "
            "PYORBSLAM3_VOCAB, or make the real images (../shared/data) available to train "
            "one (gcac vocab)")
    target = cache_dir() / f"vocab_k{k}_L{levels}_{_cache_key(files, k, levels)}.txt"
    if not target.is_file():
        train_vocabulary(target, folders, k=k, levels=levels, progress=progress)
    return target
