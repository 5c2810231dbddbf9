#!/usr/bin/python3
"""Benchmark of `python3 -m pointfan.distributed fans` on generated terrains (issues 11, 21).

For each size: generates the cloud with scripts/generate_cloud.py (fixed seed; kept in
--data-dir and reused), runs the tiled fans on a LocalCluster of --workers processes with
--memory-limit each, and reports total time, per-stage seconds, peak memory per worker, time
per tile and the scheduler overhead per task (wall time x workers - task time, per task) from
the run's JSON index. Every size but the largest runs --repeat-small times (default 3), the
largest --repeat-large times (default 1), and a size's stages are the medians of its runs: on
this shared virtual machine a run varies by +-25 % from one run to the next (the 10^8-point
partition stage took 5.0 and 9.2 s in two runs an hour apart, with the same code), which the
growth from the smaller size to the largest would otherwise carry. The runs of the sizes
alternate (round r runs every size that has an r-th run, smallest first), so that a drift of
the machine's speed over the benchmark's 20 minutes falls on every size alike instead of on the
largest alone (``--grouped``: all runs of a size, then the next). After all runs, the disk's own
time to write as many bytes as each size's output (``disk_write_s``: write and fdatasync, page cache dropped; the floor of the write stage,
which flushes its output). Before every run the page cache is dropped where this process may (root:
/proc/sys/vm/drop_caches), so that every run starts with its input on disk, as the first run
on a cluster would; `page_cache_dropped` says whether it was.

This virtual machine gives the memory its kernel frees back to its host (free page reporting,
``/sys/module/page_reporting``): the first use of such memory again is a fault in the host,
charged to the task that touches it. Dropping the page cache frees gigabytes, so the stages that
write the most fresh memory (the partition's files) pay for it, and pay more in some runs than
in others. Every run records the setting and how much memory the kernel reported during it
(``page_reporting``: order, reported MiB; null where the kernel has no such parameters).

Ends with the growth of every stage from each smaller size to the largest and a projection to
10^9 points on 8, 32 and 128 workers from the largest run's measured rates, stage by stage:
the tile stage as whole rounds of tiles (ceil(tiles / workers) times the median tile time,
tiles of the same size as here), the other stages' worker-seconds per point spread over the
workers, the measured scheduler overhead per task times the tasks per worker.

    PYTHONPATH=build/release/python /usr/bin/python3 bench/python/bench_distributed.py \
        --sizes 10000000,100000000 --data-dir /tmp/pf-bench --json out/bench/distributed.json
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def drop_page_cache():
    """Writes back and drops the page cache; False when this process may not."""
    try:
        os.sync()
        with open("/proc/sys/vm/drop_caches", "w") as f:
            f.write("3\n")
        return True
    except OSError:
        return False


def disk_write_seconds(folder, size, block=1 << 26, direct=False):
    """Seconds to write `size` bytes (random, in blocks of 64 MiB) to a new file in `folder`
    and fdatasync it, the page cache dropped before: what the disk itself needs for an output of
    that size, measured in the same run as the write stage it bounds. With `direct`, past the
    page cache (O_DIRECT, whole blocks from a page-aligned buffer, `size` rounded up to 4 KiB):
    the disk without the page cache's fresh pages, which on this virtual machine are faults in
    the host (free page reporting)."""
    import mmap

    drop_page_cache()
    data = mmap.mmap(-1, block)  # page-aligned, as O_DIRECT needs
    data.write(os.urandom(block))
    view = memoryview(data)
    if direct:
        size = -(-size // 4096) * 4096
    path = os.path.join(folder, f".disk-write-{os.getpid()}.bin")
    start = time.perf_counter()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | (os.O_DIRECT if direct else 0),
                 0o644)
    try:
        done = 0
        while done < size:
            done += os.pwrite(fd, view[:min(block, size - done)], done)
        os.fdatasync(fd)
    finally:
        os.close(fd)
        seconds = time.perf_counter() - start
        os.remove(path)
    return seconds


PAGE_REPORTING = "/sys/module/page_reporting/parameters"


def page_reporting():
    """(order, reported KiB so far) of the kernel's free page reporting, or None."""
    try:
        with open(os.path.join(PAGE_REPORTING, "page_reporting_order")) as f:
            order = int(f.read())
        with open(os.path.join(PAGE_REPORTING, "reported_kib")) as f:
            return order, int(f.read())
    except (OSError, ValueError):
        return None


def run_size(points, args):
    data = os.path.join(args.data_dir, f"terrain-{points}.ply")
    if not os.path.exists(data):
        start = time.perf_counter()
        subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "generate_cloud.py"),
                        "--points", str(points), "--out", data], check=True)
        print(f"generated {data} in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    out = os.path.join(args.data_dir, f"fans-{points}.ply")
    index_path = os.path.join(args.data_dir, f"fans-{points}.json")
    command = [sys.executable, "-m", "pointfan.distributed", "fans", data, "--out", out,
               "--workers", str(args.workers), "--memory-limit", args.memory_limit,
               "--tile-points", str(args.tile_points), "--work-dir", args.data_dir,
               "--index", index_path, "--quiet"]
    dropped = drop_page_cache() if not args.keep_page_cache else False
    print(" ".join(command), file=sys.stderr)
    reporting = page_reporting()
    subprocess.run(command, check=True)
    after = page_reporting()
    with open(index_path) as f:
        index = json.load(f)
    index["output_bytes"] = os.path.getsize(out)
    if not args.keep_output:
        os.remove(out)
    index["page_cache_dropped"] = dropped
    index["page_reporting"] = (None if reporting is None or after is None else
                               {"order": reporting[0],
                                "reported_mib": (after[1] - reporting[1]) / 1024})
    return index


def summarise(index):
    tiles = index["tiles"]
    per_tile = sorted(t["seconds"] for t in tiles)
    stages = index["stages"]
    overhead = {name: s["overhead_per_task"] for name, s in stages.items()}
    tasks = sum(s["tasks"] for s in stages.values())
    return {
        "points": index["points"], "tiles": len(tiles), "triangles": index.get("triangles"),
        "total_s": index["seconds"]["total"], "seconds": index["seconds"],
        "tile_s_median": per_tile[len(per_tile) // 2], "tile_s_max": per_tile[-1],
        "tile_points_mean": sum(t["own"] + t["halo_points"] for t in tiles) / len(tiles),
        "peak_rss_gib_per_worker": {k: v / 2 ** 30 for k, v in
                                    index["peak_rss_per_worker"].items()},
        "overhead_per_task_s": overhead, "tasks": tasks,
        # Worker-seconds per input point over all stages (tasks only).
        "task_seconds_per_point": sum(s["task_seconds_sum"] for s in stages.values()) /
                                  index["points"],
        "halo": index["halo"], "workers": index["workers"],
        # Per stage: worker-seconds and CPU seconds per input point, tasks, the slowest task
        # (what the projection needs stage by stage), and the tiles' own seconds.
        "stages": {name: {"tasks": s["tasks"],
                          "task_seconds_per_point": s["task_seconds_sum"] / index["points"],
                          "task_cpu_seconds_per_point": s["task_cpu_seconds_sum"] /
                                                        index["points"],
                          "task_seconds_max": s["task_seconds_max"]}
                   for name, s in stages.items()},
        "tile_seconds": [t["seconds"] for t in tiles],
        "tile_points": [t["own"] + t["halo_points"] for t in tiles],
        "load_average_after": list(os.getloadavg()),
        "page_cache_dropped": index["page_cache_dropped"],
        "page_reporting": index["page_reporting"],
        "output_bytes": index["output_bytes"],
        # Chunks of the write stage that went past the page cache (drivers before: absent).
        **({"direct_writes": index["direct_writes"]} if "direct_writes" in index else {}),
    }


def combine(summaries):
    """One size's runs: the run of median total time with, per stage, the median over the runs
    of its seconds and of its worker-seconds per point; every run's stage seconds kept."""
    ordered = sorted(summaries, key=lambda x: x["total_s"])
    out = dict(ordered[len(ordered) // 2])
    out["repeats"] = len(summaries)
    out["runs_seconds"] = [x["seconds"] for x in summaries]
    out["runs_page_reporting"] = [x["page_reporting"] for x in summaries]
    out["seconds"] = {name: statistics.median(x["seconds"][name] for x in summaries)
                      for name in summaries[0]["seconds"]}
    out["total_s"] = out["seconds"]["total"]
    out["stages"] = {name: dict(stage) for name, stage in out["stages"].items()}  # not the run's
    for name in out["stages"]:
        out["stages"][name]["task_seconds_per_point"] = statistics.median(
            x["stages"][name]["task_seconds_per_point"] for x in summaries)
    out["task_seconds_per_point"] = statistics.median(x["task_seconds_per_point"]
                                                      for x in summaries)
    out["tile_s_median"] = statistics.median(x["tile_s_median"] for x in summaries)
    return out


def growth(small, large):
    """Per stage (and total): seconds at the large size over seconds at the small one."""
    return {name: large["seconds"][name] / small["seconds"][name]
            for name in large["seconds"] if small["seconds"].get(name, 0) > 0}


def project(summary, points=10 ** 9, workers=(8, 32, 128)):
    """Expected seconds for `points` on each worker count, from one run's measured rates (see
    the module's text for the model): rows of (workers, tile stage, other stages, scheduler
    overhead, total)."""
    scale = points / summary["points"]
    tiles = math.ceil(summary["tiles"] * scale)
    rows = []
    for w in workers:
        tile_stage = math.ceil(tiles / w) * summary["tile_s_median"]
        others = sum(st["task_seconds_per_point"] for name, st in summary["stages"].items()
                     if name != "tiles") * points / w
        overhead = sum(st["tasks"] * scale * summary["overhead_per_task_s"][name]
                       for name, st in summary["stages"].items()) / w
        rows.append({"workers": w, "tiles": tiles, "tile_stage_s": tile_stage,
                     "other_stages_s": others, "overhead_s": overhead,
                     "total_s": tile_stage + others + overhead})
    return rows


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--sizes", default="10000000,100000000")
    parser.add_argument("--data-dir", default="/tmp/pf-bench")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--memory-limit", default="4GiB")
    parser.add_argument("--tile-points", type=int, default=1_000_000)
    parser.add_argument("--repeat-large", type=int, default=1,
                        help="runs of the largest size (medians reported)")
    parser.add_argument("--repeat-small", type=int, default=3,
                        help="runs of every size but the largest (medians reported)")
    parser.add_argument("--keep-output", action="store_true")
    parser.add_argument("--keep-page-cache", action="store_true",
                        help="do not drop the page cache before each run")
    parser.add_argument("--grouped", action="store_true",
                        help="all runs of a size before the next (default: alternating)")
    parser.add_argument("--json", help="write the summaries here")
    args = parser.parse_args()
    os.makedirs(args.data_dir, exist_ok=True)
    sizes = [int(x) for x in args.sizes.split(",")]
    repeats = {size: max(1, args.repeat_large if size == max(sizes) else args.repeat_small)
               for size in sizes}
    if args.grouped:
        order = [size for size in sizes for _ in range(repeats[size])]
    else:
        order = [size for r in range(max(repeats.values())) for size in sizes
                 if r < repeats[size]]
    runs = {size: [] for size in sizes}
    for size in order:
        runs[size].append(summarise(run_size(size, args)))
    summaries = []
    for size in sizes:
        summaries.append(combine(runs[size]))
        summaries[-1]["order"] = "grouped" if args.grouped else "alternating"
        # The disk's own time for the output's bytes (write + fdatasync), as often as the runs:
        # the write stage flushes its output, so this is its floor at this size.
        disk = [disk_write_seconds(args.data_dir, summaries[-1]["output_bytes"])
                for _ in range(repeats[size])]
        summaries[-1]["disk_write_s"] = statistics.median(disk)
        summaries[-1]["disk_write_runs_s"] = disk
        direct = [disk_write_seconds(args.data_dir, summaries[-1]["output_bytes"], direct=True)
                  for _ in range(repeats[size])]
        summaries[-1]["disk_write_direct_s"] = statistics.median(direct)
        summaries[-1]["disk_write_direct_runs_s"] = direct
        summaries[-1]["write_over_disk"] = (summaries[-1]["seconds"]["write"] /
                                            summaries[-1]["disk_write_s"])
        print(json.dumps({k: v for k, v in summaries[-1].items()
                          if k not in ("tile_seconds", "tile_points")}, indent=1))
    largest = summaries[-1]
    for summary in summaries[:-1]:
        summary["growth_to_largest"] = growth(summary, largest)
    largest["projection_1e9"] = project(largest)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summaries, f, indent=1)
    for summary in summaries[:-1]:
        print(f"\nGrowth from {summary['points']} to {largest['points']} points "
              f"({largest['points'] / summary['points']:.0f}x):")
        for name, g in summary["growth_to_largest"].items():
            print(f"  {name}: {g:.2f}x")
        print(f"  the disk's own time for the outputs' bytes: "
              f"{largest['disk_write_s'] / summary['disk_write_s']:.2f}x "
              f"({summary['disk_write_s']:.2f} s -> {largest['disk_write_s']:.2f} s; past the "
              f"page cache {summary['disk_write_direct_s']:.2f} s -> "
              f"{largest['disk_write_direct_s']:.2f} s)")
    print("\nExpected time for 10^9 points (fans), from the largest run's rates: the tile stage as "
          "whole rounds of tiles of this size, the other stages' worker-seconds per point and the "
          "measured overhead per task spread over the workers (dedicated cores like this "
          "machine's, a shared file system as fast as its disk):")
    print("| workers | tiles | tile stage (s) | other stages (s) | overhead (s) | total (s) |")
    print("|---|---|---|---|---|---|")
    for r in largest["projection_1e9"]:
        print(f"| {r['workers']} | {r['tiles']} | {r['tile_stage_s']:.0f} | "
              f"{r['other_stages_s']:.1f} | {r['overhead_s']:.1f} | {r['total_s']:.0f} |")


if __name__ == "__main__":
    main()
