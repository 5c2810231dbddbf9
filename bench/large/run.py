#!/usr/bin/python3
"""Large inputs: a 20,000,000-point cloud through `pointfan fans`, `smooth` and `reduce`.

    bench/large/run.py BUILD_DIR [--points 20000000] [--data-dir /tmp/pf-large]
                       [--out out/bench/large.json] [--ops fans,smooth,reduce]

The cloud is scripts/generate_cloud.py's terrain (binary PLY, fixed seed, constant density),
generated once into --data-dir. Each command runs as a whole process; its wall time and peak
resident memory (wait4) are reported, with bytes per point, next to the machine's 24 GiB.
Outputs are written to --data-dir and removed afterwards. JSON on --out, a table on stdout.
"""

import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def run(command):
    start = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    code = os.waitstatus_to_exitcode(status)
    out, err = proc.stdout.read().decode(), proc.stderr.read().decode()
    return code, wall, usage.ru_maxrss * 1024, out, err


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("build")
    ap.add_argument("--points", type=int, default=20_000_000)
    ap.add_argument("--data-dir", default="/tmp/pf-large")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench", "large.json"))
    ap.add_argument("--ops", default="fans,smooth,reduce")
    args = ap.parse_args()

    pointfan = os.path.join(os.path.abspath(args.build), "apps", "pointfan", "pointfan")
    os.makedirs(args.data_dir, exist_ok=True)
    cloud = os.path.join(args.data_dir, f"terrain-{args.points}.ply")
    if not os.path.exists(cloud):
        subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "generate_cloud.py"),
                        "--points", str(args.points), "--out", cloud], check=True)
    commands = {
        # The paper's fans: the default selection needs ~500 bytes per point, 10^8 points more
        # than this machine has.
        "fans": ["fans", cloud, "--triangles", "all", "--out",
                 os.path.join(args.data_dir, "fans.ply")],
        "smooth": ["smooth", cloud, "--out", os.path.join(args.data_dir, "smooth.ply"),
                   "--iterations", "2"],
        "reduce": ["reduce", cloud, "--out", os.path.join(args.data_dir, "reduce.ply"),
                   "--keep", "0.5"],
    }
    rows = []
    for op in args.ops.split(","):
        command = [pointfan] + commands[op] + ["--json", "-", "--quiet"]
        code, wall, rss, out, err = run(command)
        row = {"command": op, "points": args.points, "exit_code": code, "wall_seconds": wall,
               "peak_rss_bytes": rss, "bytes_per_point": rss / args.points,
               "args": commands[op][2:]}
        if code == 0:
            row["json"] = json.loads(out)
        else:
            row["error"] = err[-2000:]
        rows.append(row)
        print(f"{op:8s} {args.points:>11,d} points  exit {code}  {wall:8.1f} s  "
              f"peak {rss / 2**30:6.2f} GiB ({row['bytes_per_point']:.0f} B/pt)", flush=True)
        output = commands[op][3]
        if os.path.exists(output):
            os.remove(output)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump({"cloud": cloud, "rows": rows}, f, indent=2)
    return 0 if all(r["exit_code"] == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
