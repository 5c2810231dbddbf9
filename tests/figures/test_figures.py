"""Tests of scripts/figures (the README's figures from the benchmarks' JSON) and of
scripts/bench_envelope.py (the envelope around each benchmark's JSON).

The fixtures in tests/figures/fixtures/ are envelopes of real, small runs of each benchmark
(the command inside each says how small); the tests never depend on their particular values:
expected figures are recomputed here from the fixture itself.

    /usr/bin/python3 -m pytest -q tests/figures      (ctest runs it: ctest -L figures)
"""

import copy
import importlib.machinery
import importlib.util
import json
import os
import shutil
import statistics
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
FIGURES = os.path.join(ROOT, "scripts", "figures")
ENVELOPE = os.path.join(ROOT, "scripts", "bench_envelope.py")
FIXTURES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fixtures")
PYTHON = "/usr/bin/python3"


def load_figures():
    loader = importlib.machinery.SourceFileLoader("pf_figures", FIGURES)
    spec = importlib.util.spec_from_loader("pf_figures", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


figures = load_figures()


def run(*args, cwd=ROOT):
    return subprocess.run([PYTHON, FIGURES, *args], capture_output=True, text=True, cwd=cwd)


def readme(tmp_path, names, body="stale text, 1.23 s\n", before="# Title\n\nProse 7 s.\n\n"):
    text = before
    for name in names:
        text += f"## {name}\n\n<!-- figures:{name} -->\n{body}<!-- /figures:{name} -->\n\nAfter {name}.\n\n"
    path = tmp_path / "README.md"
    path.write_text(text)
    return path


def fixture(name):
    with open(os.path.join(FIXTURES, name + ".json")) as f:
        return json.load(f)


def block(text, name):
    start = text.index(f"<!-- figures:{name} -->")
    end = text.index(f"<!-- /figures:{name} -->")
    return text[start:end]


def test_a_block_is_replaced_by_the_median_and_the_rest_is_left_alone(tmp_path):
    path = readme(tmp_path, ["io"])
    original = path.read_text()
    result = run("--readme", str(path), "--from", FIXTURES)
    assert result.returncode == 0, result.stderr
    text = path.read_text()
    assert "stale text" not in text
    # Outside the block, every byte is kept.
    assert text.split("<!-- figures:io -->")[0] == original.split("<!-- figures:io -->")[0]
    assert text.split("<!-- /figures:io -->")[1] == original.split("<!-- /figures:io -->")[1]
    # The time shown is the median of the repetitions (recomputed here from the iteration
    # entries), not their mean or the first one.
    env = fixture("io")
    runs = [b["real_time"] for b in env["result"]["benchmarks"]
            if b["run_name"].startswith("BM_PointfanReadPlyBinary/") and b["run_type"] == "iteration"]
    assert len(runs) >= 3
    median_s = statistics.median(runs) * 1e-3
    assert f"**{figures.ms(median_s)}**" in block(text, "io")
    if figures.ms(statistics.fmean(runs) * 1e-3) != figures.ms(median_s):
        assert f"**{figures.ms(statistics.fmean(runs) * 1e-3)}**" not in block(text, "io")
    # The provenance line names the commit and the command of the envelope.
    assert env["commit"][:10] in block(text, "io")
    assert env["command"] in block(text, "io")


def test_rewriting_twice_changes_nothing(tmp_path):
    names = sorted(figures.RENDERERS)
    path = readme(tmp_path, names)
    assert run("--readme", str(path), "--from", FIXTURES).returncode == 0
    once = path.read_bytes()
    assert run("--readme", str(path), "--from", FIXTURES).returncode == 0
    assert path.read_bytes() == once
    check = run("--readme", str(path), "--from", FIXTURES, "--check")
    assert check.returncode == 0, check.stdout + check.stderr


def test_check_detects_a_changed_figure_and_leaves_the_file_alone(tmp_path):
    path = readme(tmp_path, ["modelling"])
    assert run("--readme", str(path), "--from", FIXTURES).returncode == 0
    good = path.read_text()
    assert run("--readme", str(path), "--from", FIXTURES, "--check").returncode == 0
    # Someone types a figure by hand inside the block.
    tampered = good.replace("takes **", "takes **9", 1)
    assert tampered != good
    path.write_text(tampered)
    check = run("--readme", str(path), "--from", FIXTURES, "--check")
    assert check.returncode == 1
    assert "takes **9" in check.stdout and check.stdout.startswith("---")
    assert path.read_text() == tampered  # --check never writes


def test_check_detects_a_changed_json(tmp_path):
    folder = tmp_path / "figures"
    folder.mkdir()
    shutil.copy(os.path.join(FIXTURES, "modelling.json"), folder)
    path = readme(tmp_path, ["modelling"])
    assert run("--readme", str(path), "--from", str(folder)).returncode == 0
    env = fixture("modelling")
    env["result"]["edit"]["seconds"] = env["result"]["edit"]["seconds"] * 3 + 1
    (folder / "modelling.json").write_text(json.dumps(env))
    check = run("--readme", str(path), "--from", str(folder), "--check")
    assert check.returncode == 1
    assert figures.secs(env["result"]["edit"]["seconds"]) in check.stdout


def test_a_missing_json_is_an_error_naming_the_file_and_nothing_is_written(tmp_path):
    folder = tmp_path / "figures"
    folder.mkdir()
    shutil.copy(os.path.join(FIXTURES, "io.json"), folder)
    path = readme(tmp_path, ["io", "knn"])
    original = path.read_text()
    result = run("--readme", str(path), "--from", str(folder))
    assert result.returncode == 2
    assert os.path.join(str(folder), "knn.json") in result.stderr or "knn.json: missing" in result.stderr
    assert path.read_text() == original  # not even the io block, whose JSON is there
    assert run("--readme", str(path), "--from", str(folder), "--check").returncode == 2


def test_a_missing_key_names_the_bench_and_the_key(tmp_path):
    folder = tmp_path / "figures"
    folder.mkdir()
    env = fixture("reduction")
    del env["result"]["pointfan"]["fan_distance_mean"]
    (folder / "reduction.json").write_text(json.dumps(env))
    path = readme(tmp_path, ["reduction"])
    result = run("--readme", str(path), "--from", str(folder))
    assert result.returncode == 2
    assert "benchmark 'reduction' has no key 'result.pointfan.fan_distance_mean'" in result.stderr


def test_medians_are_preferred_where_runs_were_recorded():
    env = {"name": "x", "result": {"plain": 2.0, "timed": {"runs": [5.0, 1.0, 3.0], "median": 3.0},
                                   "list": [4.0, 9.0, 1.0], "text": "a", "nomedian": {"runs": [1.0]}}}
    src = figures.Source("x", env, "x.json")
    assert src.number("plain") == 2.0
    assert src.number("timed") == 3.0
    assert src.number("list") == 4.0
    with pytest.raises(KeyError) as error:
        src.number("nomedian")
    assert "result.nomedian.median" in str(error.value) and "'x'" in str(error.value)
    with pytest.raises(KeyError):
        src.number("text")
    with pytest.raises(KeyError) as error:
        src.number("absent.deeper")
    assert "result.absent" in str(error.value)
    assert "result.timed.median" in src.keys and "result.plain" in src.keys


def test_the_text_says_how_many_runs_a_time_is_the_median_of(tmp_path):
    env = fixture("reduction")
    one = figures.render_reduction(figures.Source("reduction", env, "x"))
    assert "times from one run" in one
    env["result"]["pointfan"]["seconds"] = {"runs": [3.0, 1.0, 2.0], "median": 2.0}
    three = figures.render_reduction(figures.Source("reduction", env, "x"))
    assert "times from the median of 3 runs" in three and "**2.00 s**" in three


def test_google_benchmark_median_aggregate_or_median_of_runs():
    entries = [{"run_name": "BM_A/real_time", "run_type": "iteration", "real_time": t, "time_unit": "ms"}
               for t in (10.0, 30.0, 20.0)]
    src = figures.Source("g", {"result": {"benchmarks": entries}}, "g.json")
    assert src.gbench_seconds("BM_A") == pytest.approx(0.020)
    entries.append({"run_name": "BM_A/real_time", "run_type": "aggregate", "aggregate_name": "median",
                    "real_time": 25.0, "time_unit": "ms"})
    assert src.gbench_seconds("BM_A") == pytest.approx(0.025)
    # A prefix names a benchmark only up to a "/": BM_A is not BM_AB.
    entries.append({"run_name": "BM_AB/real_time", "run_type": "iteration", "real_time": 1.0, "time_unit": "s"})
    assert src.gbench_seconds("BM_AB") == 1.0
    with pytest.raises(KeyError):
        src.gbench_seconds("BM_C")


def test_every_renderer_reads_only_keys_its_fixture_has(tmp_path):
    for name, renderer in figures.RENDERERS.items():
        bench = figures.bench_of(name)
        src = figures.Source(bench, fixture(bench), f"{bench}.json")
        text = renderer(src)
        assert text.strip(), name
        assert src.keys, name
        for key in src.keys:
            plain = key.split(" (")[0]
            if "[" in plain or plain.endswith("[].method") or plain.endswith("[].points"):
                continue  # Google Benchmark entries and row lookups are checked by gbench/rows
            assert src.has(plain), (name, key)


def test_each_fixture_figure_reaches_the_text():
    # Changing a figure the renderer reads changes its text: the figures are not constants.
    cases = {"modelling": ("edit", "seconds"), "smoothing": ("runs", 0, "taubin", "seconds_smoothing"),
             "reduction": ("pointfan", "fan_distance_mean"), "large": ("rows", 0, "wall_seconds"),
             "fans": ("rows", 0, "seconds"), "registration": ("ours", "seconds", "registration"),
             "distributed": (0, "total_s"), "table1": ("rows", 0, "seconds"),
             "baselines": ("rows", 0, "ours", "seconds_library"),
             "sweep": ("artifacts", "noise", "levels", 0, "methods", "fans", "fscore"),
             "csg": ("cases", 1, "tree", "a_in_b", "wrong_beyond"),
             "tiles": ("sizes", 0, "tile_rate_ratio")}
    for bench, path in cases.items():
        env = fixture(bench)
        before = figures.RENDERERS[bench](figures.Source(bench, env, "x"))
        changed = copy.deepcopy(env)
        node = changed["result"]
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = node[path[-1]] * 7.3 + 0.5
        after = figures.RENDERERS[bench](figures.Source(bench, changed, "x"))
        assert before != after, bench


def test_unknown_and_unpaired_markers_are_errors(tmp_path):
    path = readme(tmp_path, ["nosuchbench"])
    result = run("--readme", str(path), "--from", FIXTURES)
    assert result.returncode == 2 and "no renderer for block 'nosuchbench'" in result.stderr
    path.write_text("<!-- figures:io -->\ntext\n")
    result = run("--readme", str(path), "--from", FIXTURES)
    assert result.returncode == 2 and "never closed" in result.stderr
    path.write_text("<!-- figures:io -->\n<!-- figures:knn -->\n<!-- /figures:knn -->\n<!-- /figures:io -->\n")
    result = run("--readme", str(path), "--from", FIXTURES)
    assert result.returncode == 2 and "opens inside" in result.stderr
    path.write_text("text <!-- figures:io --> more\n")
    result = run("--readme", str(path), "--from", FIXTURES)
    assert result.returncode == 2 and "alone on its line" in result.stderr


def test_only_rewrites_the_blocks_named(tmp_path):
    path = readme(tmp_path, ["io", "knn"])
    result = run("--readme", str(path), "--from", FIXTURES, "--only", "knn")
    assert result.returncode == 0, result.stderr
    text = path.read_text()
    assert "stale text" in block(text, "io")
    assert "stale text" not in block(text, "knn")


def test_copy_from_takes_envelopes_only(tmp_path):
    source, target = tmp_path / "out", tmp_path / "docs"
    source.mkdir()
    shutil.copy(os.path.join(FIXTURES, "io.json"), source)
    path = readme(tmp_path, ["io"])
    result = run("--readme", str(path), "--from", str(target), "--copy-from", str(source))
    assert result.returncode == 0, result.stderr
    assert (target / "io.json").read_bytes() == (source / "io.json").read_bytes()
    assert "stale text" not in path.read_text()
    (source / "knn.json").write_text(json.dumps({"benchmarks": []}))  # raw output, no envelope
    result = run("--readme", str(path), "--from", str(target), "--copy-from", str(source))
    assert result.returncode == 2 and "not an envelope" in result.stderr
    assert not (target / "knn.json").exists()


def test_the_envelope_records_where_the_figures_come_from(tmp_path):
    raw, out = tmp_path / "raw.json", tmp_path / "out" / "x.json"
    command = [PYTHON, "-c", f"import json; json.dump({{'seconds': 1.5}}, open({str(raw)!r}, 'w'))"]
    result = subprocess.run([PYTHON, ENVELOPE, "x", "--out", str(out), "--result", str(raw),
                             "--env", "PF_SOMETHING=a b", "--", *command],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    env = json.loads(out.read_text())
    head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    assert env["name"] == "x" and env["result"] == {"seconds": 1.5}
    assert env["commit"] == head and isinstance(env["dirty"], bool)
    assert env["command"].startswith("PF_SOMETHING='a b' " + PYTHON + " -c ")
    assert env["date"].endswith("Z")
    for key in ("cpu", "cores", "memory_gib", "os", "compiler"):
        assert key in env["machine"]
    assert env["machine"]["cores"] == os.cpu_count()
    assert len(env["load_average_before"]) == 3
    # A failing command writes nothing and passes its exit code on.
    out.unlink()
    failing = subprocess.run([PYTHON, ENVELOPE, "x", "--out", str(out), "--result", str(raw), "--",
                              PYTHON, "-c", "import sys; sys.exit(3)"], capture_output=True, text=True, cwd=ROOT)
    assert failing.returncode == 3 and not out.exists()


def test_scripts_bench_lists_the_benchmarks_and_refuses_unknown_names():
    bench = os.path.join(ROOT, "scripts", "bench")
    bare = subprocess.run([bench], capture_output=True, text=True, cwd=ROOT)
    assert bare.returncode == 2
    for name in figures.BENCHES:
        assert name in bare.stderr
    unknown = subprocess.run([bench, "--no-build", "io", "nosuch"], capture_output=True, text=True, cwd=ROOT)
    assert unknown.returncode == 2 and "unknown benchmark 'nosuch'" in unknown.stderr
    assert not os.path.exists(os.path.join(ROOT, "out", "bench", "nosuch.json"))


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
