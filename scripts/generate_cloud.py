#!/usr/bin/python3
"""Writes a large procedural point cloud as a binary little-endian PLY file (x y z doubles).

The surface is a terrain z = h(x, y) (a sum of a few sine waves plus a ridge) over a square
whose side grows with sqrt(N), so the point density, and with it the neighbour distances, is
the same for every N: clouds of 10^7 and 10^8 points differ only in extent, which is what a
linear-scaling benchmark wants. Points are uniform in x and y, in random order, from a fixed
seed; they are generated and written in chunks, so memory stays at a few tens of MB whatever N.

    /usr/bin/python3 scripts/generate_cloud.py --points 100000000 --out /tmp/cloud-1e8.ply
"""

import argparse
import os
import sys

import numpy as np

#: Points per square unit: a spacing of about 1 / sqrt(DENSITY) = 0.1 model units.
DENSITY = 100.0


def height(x, y):
    """The terrain: smooth waves of wavelengths ~2-30 units and amplitude ~1, and a ridge."""
    return (0.8 * np.sin(0.21 * x) * np.cos(0.17 * y) + 0.3 * np.sin(1.3 * x + 0.7 * y) +
            0.15 * np.cos(2.9 * y - 0.4 * x) + 1.5 * np.exp(-((x - y) * 0.05) ** 2))


def generate(path, points, seed=1, chunk=1_000_000, progress=None):
    side = float(np.sqrt(points / DENSITY))
    header = ("ply\nformat binary_little_endian 1.0\n"
              f"comment pointfan scripts/generate_cloud.py seed {seed} side {side!r}\n"
              f"element vertex {points}\nproperty double x\nproperty double y\n"
              "property double z\nend_header\n").encode("ascii")
    tmp = f"{path}.tmp-{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            f.write(header)
            for start in range(0, points, chunk):
                count = min(chunk, points - start)
                # One generator per chunk, seeded by (seed, chunk index): any chunk can be
                # regenerated alone and the file does not depend on the chunk order.
                rng = np.random.default_rng([seed, start // chunk])
                xyz = np.empty((count, 3), dtype="<f8")
                xyz[:, 0] = rng.random(count) * side
                xyz[:, 1] = rng.random(count) * side
                xyz[:, 2] = height(xyz[:, 0], xyz[:, 1])
                xyz.tofile(f)
                if progress:
                    progress(start + count, points)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return side


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--points", type=int, required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--chunk", type=int, default=1_000_000, help="points per write")
    args = parser.parse_args(argv)
    if args.points < 1 or args.chunk < 1:
        print("generate_cloud: error: --points and --chunk must be positive", file=sys.stderr)
        return 2
    show = sys.stderr.isatty()

    def progress(done, total):
        if show:
            print(f"\r{done / total:6.1%}", end="", file=sys.stderr)

    side = generate(args.out, args.points, args.seed, args.chunk, progress)
    if show:
        print(file=sys.stderr)
    print(f"{args.out}: {args.points} points on a {side:.1f} x {side:.1f} terrain")
    return 0


if __name__ == "__main__":
    sys.exit(main())
