#!/usr/bin/python3
"""The three triangle sets of `pointfan fans` side by side, one run.

    bench/fans/triangle_sets.py BUILD_DIR [--out out/bench/triangles.json] [--threads N]
                                [--points 1000000]

For each input, `pointfan fans --triangles all|select|cover` (k = 8, its defaults otherwise):
triangles per point, boundary points, the selection's or cover's seconds and the whole
command's. Inputs: CGAL's demo meshes (the vertices; data/meshes, unpacked by scripts/setup),
evenly and unevenly sampled, each set then rendered against the mesh itself by `pointfan
evaluate` (8 views, 512 pixels: PSNR, coverage); the Stanford scans where ../shared/data (or
PF_SHARED_DATA_DIR) holds them, bun000 evaluated against the zippered reconstruction (the scan
is in its frame); and an area-uniform sample of bunny00.off (`pointfan sample --seed 1`) of
--points points for the time. Every process gets --threads threads. JSON on --out, a table on
stdout.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))

MESHES = ["bunny00.off", "armadillo.off", "elephant.off", "cow.off", "ChineseDragon-10kv.off",
          "fandisk.off", "mushroom.off", "camel.off", "homer.off", "man.off", "turbine.off",
          "eight.off", "ellipsoid.off", "rotor_small.off", "couplingdown.off", "cheese.off",
          "anchor.off"]
SCANS = [("bun000.ply", "stanford-bunny/data/bun000.ply",
          "stanford-bunny/reconstruction/bun_zipper.ply"),
         ("dragonStandRight_0.ply", "stanford-dragon-stand/dragonStandRight_0.ply", None),
         ("happyStandRight_0.ply", "stanford-happy-stand/happyStandRight_0.ply", None)]
SETS = ["all", "select", "cover"]


def shared_data():
    return os.environ.get("PF_SHARED_DATA_DIR", os.path.join(ROOT, "..", "shared", "data"))


def fans(pointfan, path, tmp, triangle_set, threads):
    out, report = os.path.join(tmp, f"{triangle_set}.ply"), os.path.join(tmp, f"{triangle_set}.json")
    subprocess.run([pointfan, "--quiet", "--threads", str(threads), "fans", path, "--triangles",
                    triangle_set, "--out", out, "--json", report], check=True,
                   stdout=subprocess.DEVNULL)
    with open(report) as f:
        j = json.load(f)
    seconds = j["seconds"]
    return out, {"points": j["points"], "triangles": j["triangles"],
                 "triangles_per_point": j["triangles_per_point"],
                 "boundary_points": j["boundary_points"],
                 "seconds_total": seconds["total"],
                 "seconds_set": seconds.get("selection", seconds.get("cover", 0.0)),
                 "peak_rss_bytes": j["peak_rss_bytes"]}


def evaluate(pointfan, reference, meshes, tmp, threads):
    folder, report = os.path.join(tmp, "evaluate"), os.path.join(tmp, "evaluate.json")
    command = [pointfan, "--quiet", "--threads", str(threads), "evaluate", "--reference", reference,
               "--out", folder, "--json", report]
    for name, path in meshes.items():
        command += ["--candidate", f"{name}={path}"]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    with open(report) as f:
        c = json.load(f)["candidates"]
    return {name: {"psnr": c[name]["psnr"], "coverage": c[name]["coverage"]} for name in meshes}


def measure(pointfan, name, path, reference, threads, kind):
    with tempfile.TemporaryDirectory() as tmp:
        row = {"name": name, "kind": kind, "sets": {}}
        outputs = {}
        for s in SETS:
            outputs[s], row["sets"][s] = fans(pointfan, path, tmp, s, threads)
        row["points"] = row["sets"]["all"]["points"]
        if reference:
            for s, m in evaluate(pointfan, reference, outputs, tmp, threads).items():
                row["sets"][s].update(m)
        return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("build")
    parser.add_argument("--out", default=os.path.join(ROOT, "out", "bench", "raw", "triangles.json"))
    parser.add_argument("--threads", type=int, default=os.cpu_count())
    parser.add_argument("--points", type=int, default=1000000)
    args = parser.parse_args()
    pointfan = os.path.join(args.build, "apps", "pointfan", "pointfan")
    data = os.environ.get("PF_DATA_DIR", os.path.join(ROOT, "data"))
    rows = []
    for m in MESHES:
        path = os.path.join(data, "meshes", m)
        if not os.path.exists(path):
            print(f"skipped {m}: not in {data}/meshes (scripts/setup unpacks CGAL's demo data)",
                  file=sys.stderr)
            continue
        rows.append(measure(pointfan, m, path, path, args.threads, "cgal mesh"))
    for name, relative, reference in SCANS:
        path = os.path.join(shared_data(), relative)
        if not os.path.exists(path):
            print(f"skipped {name}: {path} absent", file=sys.stderr)
            continue
        ref = os.path.join(shared_data(), reference) if reference else None
        rows.append(measure(pointfan, name, path, ref if ref and os.path.exists(ref) else None,
                            args.threads, "stanford scan"))
    with tempfile.TemporaryDirectory() as tmp:
        sample = os.path.join(tmp, "sample.ply")
        subprocess.run([pointfan, "--quiet", "--seed", "1", "sample",
                        os.path.join(data, "meshes", "bunny00.off"), "--points", str(args.points),
                        "--out", sample], check=True, stdout=subprocess.DEVNULL)
        rows.append(measure(pointfan, f"bunny00.off, {args.points} random points", sample, None,
                            args.threads, "sample"))
    result = {"threads": args.threads, "k": 8, "sets": SETS, "rows": rows,
              "machine": platform.node()}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1)
    print(f"{'input':42} {'points':>9} " + " ".join(f"{s + ' n':>9} {s + ' dB':>9}" for s in SETS))
    for r in rows:
        cells = []
        for s in SETS:
            v = r["sets"][s]
            cells.append(f"{v['triangles_per_point']:9.2f} " +
                         (f"{v['psnr']:9.2f}" if "psnr" in v else f"{'':9}"))
        print(f"{r['name'][:42]:42} {r['points']:9d} " + " ".join(cells))


if __name__ == "__main__":
    main()
