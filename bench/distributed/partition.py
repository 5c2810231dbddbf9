#!/usr/bin/python3
"""The partition stage alone (issue 21): every chunk of a binary PLY file partitioned into T
tiles by W processes at once, as the distributed driver's workers do it, without Dask.

    PYTHONPATH=build/release/python bench/distributed/partition.py IN.ply --tiles 100
        [--workers 2] [--chunk-points 2000000] [--halo H | --index FANS.json] [--rounds 3]
        [--work-dir /tmp/pf-partition] [--direct 0|1]

The tiles are the kd split of a uniform sample of 200,000 points (seed 1), the halo is --halo or
the `halo` of a distributed run's JSON index (--index), else 1 % of the bounding box's diagonal.
Process w of --workers partitions chunks w, w + W, ... in order into the work folder (deleted
after each round); each round prints every process's wall seconds and the round's wall time
(the slowest process). A process's first chunk pays for the memory it then keeps, as a Dask
worker's first task does. --direct says whether the files go past the page cache (default:
as `pointfan.tiling.direct_writes` decides).
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import time


def _refuse(message):
    print(f"partition.py: {message}", file=sys.stderr)
    sys.exit(2)


def _worker(args):
    import numpy as np
    from pointfan import tiling

    layout = tiling.ply_layout(args.input)
    rng = np.random.default_rng(1)
    take = np.sort(rng.choice(layout.count, min(200_000, layout.count), replace=False))
    tiles = tiling.kd_split(tiling.read_positions_at(layout, take), args.tiles)
    lo, hi = tiling.extended_boxes(tiles, args.halo)
    direct = tiling.direct_writes() if args.direct is None else args.direct == 1
    chunks = tiling.chunk_ranges(layout.count, args.chunk_points)
    os.makedirs(args.work_dir, exist_ok=True)
    start = time.perf_counter()
    for i in range(args.worker, len(chunks), args.workers):
        first, count = chunks[i]
        tiling.partition_range(layout, first, count, tiles, lo, hi,
                               os.path.join(args.work_dir, f"part-{i:06d}.bin"), direct=direct)
    print(json.dumps({"worker": args.worker, "seconds": time.perf_counter() - start,
                      "chunks": len(range(args.worker, len(chunks), args.workers))}), flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("input")
    parser.add_argument("--tiles", type=int, required=True)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--chunk-points", type=int, default=2_000_000)
    parser.add_argument("--halo", type=float)
    parser.add_argument("--index")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--work-dir", default="/tmp/pf-partition")
    parser.add_argument("--direct", type=int, choices=(0, 1))
    parser.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    from pointfan import tiling
    try:
        layout = tiling.ply_layout(args.input)
    except tiling.TilingError as error:
        _refuse(str(error))
    if layout is None:
        _refuse(f"{args.input}: not a binary PLY file of fixed-size vertices")
    if args.worker is not None:
        _worker(args)
        return
    if args.halo is None and args.index:
        with open(args.index) as f:
            args.halo = json.load(f)["halo"]
    if args.halo is None:
        p = tiling.read_positions_at(layout, range(0, layout.count, max(1, layout.count // 1000)))
        args.halo = 0.01 * float(((p.max(axis=0) - p.min(axis=0)) ** 2).sum() ** 0.5)
    command = [sys.executable, os.path.abspath(__file__), args.input, "--tiles", str(args.tiles),
               "--workers", str(args.workers), "--chunk-points", str(args.chunk_points),
               "--halo", repr(args.halo), "--work-dir", args.work_dir]
    if args.direct is not None:
        command += ["--direct", str(args.direct)]
    for r in range(args.rounds):
        shutil.rmtree(args.work_dir, ignore_errors=True)
        start = time.perf_counter()
        runs = [subprocess.Popen(command + ["--worker", str(w)], stdout=subprocess.PIPE, text=True)
                for w in range(args.workers)]
        outputs = [p.communicate()[0] for p in runs]
        if any(p.returncode != 0 for p in runs):
            _refuse("a worker process failed (its error above)")
        results = [json.loads(out) for out in outputs]
        wall = max(x["seconds"] for x in results)
        print(f"round {r + 1}: " + ", ".join(f"worker {x['worker']} {x['seconds']:.3f} s "
                                             f"({x['chunks']} chunks)" for x in results)
              + f"; slowest {wall:.3f} s (with start-up {time.perf_counter() - start:.2f} s)",
              flush=True)
    shutil.rmtree(args.work_dir, ignore_errors=True)


if __name__ == "__main__":
    main()
