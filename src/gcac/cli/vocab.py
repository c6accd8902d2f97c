"""``gcac vocab --out FILE [--k 10 --levels 5] [DIRS ...]``: train an ORB vocabulary.

Trains a DBoW2 text vocabulary for ORB-SLAM3 (the ``gcac bench --tracker orbslam3-*``
judge) from the images under DIRS (default: the real images of ``../shared/data``):
ORB descriptors clustered by hierarchical k-majority, TF-IDF weights
(:mod:`gcac.evaluate.vocab`). Writes FILE and FILE.json (k, L, the images used and their
SHA-256). ORB-SLAM3's own ``ORBvoc.txt``, where you have it, needs no training: point
``--vocab`` or ``$PYORBSLAM3_VOCAB`` at it. k=10, L=5 from the default images: about 20 s
of clustering; k=10, L=3: about 8 s.
"""
from __future__ import annotations

import argparse
import json
import sys

__all__ = ["add_parser", "run"]


def add_parser(sub) -> None:
    p = sub.add_parser("vocab", help="train a DBoW2 ORB vocabulary for the ORB-SLAM3 judge",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dirs", nargs="*", metavar="DIR",
                   help="image folders or files (default: ../shared/data's real images)")
    p.add_argument("--out", required=True, metavar="FILE", help="vocabulary file to write")
    p.add_argument("--k", type=int, default=10, help="branching factor, 2..20 (default 10)")
    p.add_argument("--levels", type=int, default=5, help="depth L, 1..10 (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the k-means++ draws")
    p.add_argument("--features", type=int, default=1000, help="ORB features per view")
    p.add_argument("--json", action="store_true", help="print the record as JSON on stdout")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..evaluate.vocab import train_vocabulary

    if args.features < 1:
        raise ValueError(f"--features must be >= 1, got {args.features}")
    record = train_vocabulary(args.out, args.dirs or None, k=args.k, levels=args.levels,
                              seed=args.seed, n_features=args.features)
    if args.json:
        json.dump({**record, "path": args.out}, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"{record['words']} words, {record['nodes']} nodes from {record['descriptors']} "
              f"descriptors of {record['views']} views ({len(record['images'])} images); "
              f"clustering {record['cluster_s']:.1f} s")
        print(f"wrote {args.out} and {args.out}.json")
    return 0
