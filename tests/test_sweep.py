"""fx sweep: the grid syntax, cells equal to single renders on a local 2-worker Dask cluster, the cache,
a bad value failing only its cell, and the sequential fallback without the cluster extra."""

import os
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

import effects
import render
from fx import cli, params, sweep
from fx.errors import ParameterError
from fx.sweep import cache as caching
from fx.sweep import engine, grid, jobs
from render import sheet as sheets

RUN = sweep.run

SIZE = (96, 64)
PRESET = "rain"  # the cheapest preset to build: two pools, so the fewest kernels to compile per variant


def cell(image, layout, index):
    x, y = layout.box(index)
    return image[y : y + SIZE[1], x : x + SIZE[0]]


# ---- the grid: parsed up front, no Taichi --------------------------------------------------------

MODEL = effects.get("fireworks").params


def test_lists_ranges_and_seeds():
    assert grid.parse_set(MODEL, "burst.count=100,200,400").values == ("100", "200", "400")
    assert grid.parse_set(MODEL, "spark.drag=0.5:2:4").values == ("0.5", "1.0", "1.5", "2.0")
    assert grid.parse_set(MODEL, "spark.drag=0:1:4").values == ("0.0", "0.333333", "0.666667", "1.0")
    assert grid.parse_set(MODEL, "burst.count=100:400:4").values == ("100", "200", "300", "400")
    assert grid.parse_set(MODEL, 'burst.patterns=["ring","willow"],["peony"]').values == (
        '["ring","willow"]',
        '["peony"]',
    )
    assert grid.parse_set(MODEL, "burst.palette=gold").values == ("gold",)
    assert grid.parse_seeds("0-3") == (0, 1, 2, 3)
    assert grid.parse_seeds("0,5,9") == (0, 5, 9)
    assert grid.parse_seeds("0-2,7") == (0, 1, 2, 7)
    axes, variants = grid.product(MODEL, ["burst.count=1,2,3", "spark.drag=0.5:2:4", "look.bloom=1"], (0, 1))
    assert len(variants) == 3 * 4 * 2
    assert variants[0].sets == ("burst.count=1", "spark.drag=0.5", "look.bloom=1") and variants[0].seed == 0
    assert variants[1].seed == 1 and variants[2].sets[1] == "spark.drag=1.0"  # seeds innermost, row-major
    names = grid.short_names([a.key for a in axes if a.varied])
    assert grid.label(variants[3], names, seeds_varied=True) == "count=1  drag=1.0  seed 1"


@pytest.mark.parametrize(
    "item, message",
    [
        ("burst.cout=1,2", "unknown parameter 'burst.cout'; did you mean 'burst.count'?"),
        ("drag=0.5:2:4", "unknown parameter 'drag'; did you mean 'spark.drag'?"),
        ("spark.drag=0.5:2", "a range is lo:hi:n"),
        ("spark.drag=0.5:x:3", "'x' is not a finite number"),
        ("spark.drag=0.5:2:0", "the count '0' is not allowed"),
        ("burst.count=1:2:3", "burst.count is a whole number and these steps are not"),
        ("burst.palette=a:b:2", "burst.palette is not a number"),
        ("burst.count=1,,2", "has an empty item"),
        ("burst.count", "use name=value"),
    ],
)
def test_malformed_sets_fail_up_front(item, message):
    with pytest.raises(ParameterError, match=None) as caught:
        grid.parse_set(MODEL, item)
    assert message in str(caught.value)


@pytest.mark.parametrize(
    "text, message",
    [("3-1", "runs backwards"), ("a", "is not allowed"), ("1,1", "names a seed twice"), ("-1", "is not allowed")],
)
def test_bad_seeds_fail_up_front(text, message):
    with pytest.raises(ParameterError) as caught:
        grid.parse_seeds(text)
    assert message in str(caught.value)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--set", "burst.cout=1,2"], "did you mean 'burst.count'?"),
        (["--set", "burst.count=1:2"], "a range is lo:hi:n"),
        (["--set", "burst.count=-1,-2"], "every variant was rejected; the first: burst.count=-1"),
        (["--seeds", "4-2"], "runs backwards"),
        (["--frames", "5", "--frame", "6"], "--frame 6 is out of range"),
        (["--workers", "-1"], "--workers -1 is not allowed"),
        (["--set", "burst.count=1", "--set", "burst.count=2"], "is given twice"),
        (["-o", "{tmp}/s.gif"], "the sheet is a .png"),
        (["--gif", "--frames", "3000", "--size", "1024x1024", "--seeds", "0-7"], "GiB in memory"),
        (["-o", "{tmp}/missing/s.png"], "does not exist"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2_and_no_file(tmp_path, capsys, args, message):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    out = [] if "-o" in args else ["-o", str(tmp_path / "s.png")]
    assert cli.main(["sweep", "fireworks", "--frames", "2", "--size", "32x32", *out, *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []


# ---- on a real local cluster -------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster_address():
    from distributed import Client

    with engine.local_cluster(2) as address:
        yield address
        with Client(address, set_as_default=False) as client:  # keep the workers' kernels for the next run
            ended = client.run(jobs.finish_worker)
        assert True in ended.values()  # a worker that ran jobs had a runtime to end


def test_2x2_sweep_on_2_workers_equals_single_renders(tmp_path, cluster_address):
    out, cache = tmp_path / "sheet.png", tmp_path / "cache"
    report = sweep.run(
        PRESET,
        ["wind.speed=-4,4", "look.exposure=2"],
        seeds="0,1",
        frames=10,
        animate=True,
        size=SIZE,
        out=out,
        cluster=cluster_address,
        cache_dir=cache,
    )
    assert report.failures == {} and len(report.rendered) == 4 and report.cached == []
    assert all(not where.endswith(f":{os.getpid()}") for where in report.where.values())  # ran on the workers
    image = iio.imread(out)
    movie = iio.imread(report.animation, index=None)
    assert image.shape[:2] == report.layout.size[::-1] == movie.shape[1:3]
    assert len(movie) > 5  # (Pillow folds identical consecutive frames into one longer frame)
    for variant, key in zip(report.variants, report.keys):
        effect = effects.build(PRESET, sets=variant.sets, seed=variant.seed)
        render.animate(effect.scene, effect.view, 10, tmp_path / f"ref{variant.index}.png", size=SIZE)  # lossless
        reference = np.stack([iio.imread(p) for p in sorted(tmp_path.glob(f"ref{variant.index}_*.png"))])
        assert reference[-1].std() > 1.0  # there is something in the cell to compare
        # Measured bit-identical. Allowed: 1 LSB on under 1 % of pixels, because the splats add into the
        # HDR buffer with float atomics, which sum in thread order (the workers run 1 thread, this process 2).
        got = cell(image, report.layout, variant.index).astype(int)
        assert np.abs(got - reference[-1]).max() <= 1 and np.mean(got != reference[-1]) < 0.01
        with np.load(cache / f"{key}.npz") as stored:  # every frame of the animated cell
            frames = stored["frames"].astype(int)
        assert frames.shape == reference.shape
        assert np.abs(frames - reference).max() <= 1 and np.mean(frames != reference) < 0.01
    assert report.labels == ["speed=-4  seed 0", "speed=-4  seed 1", "speed=4  seed 0", "speed=4  seed 1"]


def test_a_bad_value_fails_only_its_cell(tmp_path, cluster_address, capsys, monkeypatch):
    reports = []
    monkeypatch.setattr(sweep, "run", lambda *a, **k: reports.append(RUN(*a, **k)) or reports[-1])  # keep the report
    out = tmp_path / "sheet.png"
    code = cli.main(
        [
            "sweep",
            PRESET,
            "--set",
            "drops.rate=2000,-5",
            "--frames",
            "6",
            "--size",
            f"{SIZE[0]}x{SIZE[1]}",
            "--cluster",
            cluster_address,
            "--no-cache",
            "-o",
            str(out),
        ]
    )
    captured = capsys.readouterr()
    assert code == 1
    assert "variant 2 (rate=-5) failed: drops.rate=-5: input should be greater than or equal to 0" in captured.err
    assert "1 of 2 variants failed" in captured.err and "rendered 1 on the Dask cluster" in captured.out
    image, layout = iio.imread(out), reports[0].layout
    assert np.mean(np.all(cell(image, layout, 1) == sheets.FAILED, axis=-1)) > 0.5  # the red panel, with its text
    good = cell(image, layout, 0)
    assert not np.any(np.all(good == sheets.FAILED, axis=-1)) and good.std() > 1.0  # a rendered cell


def test_a_job_failing_on_a_worker_does_not_stop_the_others(cluster_address):
    Job = jobs.Job
    work = [
        Job("good", PRESET, ("drops.rate=500",), 0, 30.0, SIZE, 2, False),
        Job("bad", PRESET, ("drops.rate=-5",), 0, 30.0, SIZE, 2, False),  # the worker's own check refuses it
        Job("nan", PRESET, ("wind.speed=nan",), 0, 30.0, SIZE, 2, False),
    ]
    results = {}
    engine.run(engine.Plan("remote", address=cluster_address), work, lambda r: results.__setitem__(r.key, r))
    assert results["good"].error is None and results["good"].frames.shape == (1, SIZE[1], SIZE[0], 3)
    assert "drops.rate=-5" in results["bad"].error and results["bad"].frames is None
    assert "wind.speed=nan is not allowed" in results["nan"].error


def test_the_default_plan_starts_its_own_local_cluster():
    work = [jobs.Job(f"j{k}", PRESET, (f"wind.speed={k}",), 0, 30.0, SIZE, 2, False) for k in range(2)]
    how = engine.plan(len(work))
    assert how.kind == "local" and how.workers == min(2, os.cpu_count())
    results = []
    engine.run(how, work, results.append)
    assert sorted(r.key for r in results) == ["j0", "j1"] and all(r.error is None for r in results)
    assert all(not r.where.endswith(f":{os.getpid()}") for r in results)


# ---- the cache and the fallback, in this process -------------------------------------------------


def test_the_cache_renders_only_what_changed(tmp_path, monkeypatch):
    calls = []
    real = engine.render_job
    monkeypatch.setattr(engine, "render_job", lambda job: calls.append(job.sets) or real(job))
    cache = tmp_path / "cache"
    common = dict(seeds="0", frames=6, size=SIZE, out=tmp_path / "s.png", cache_dir=cache, workers=0)
    first = sweep.run(PRESET, ["wind.speed=-4,4"], **common)
    assert len(calls) == 2 and len(first.rendered) == 2
    stamps = {p.name: p.stat().st_mtime_ns for p in cache.iterdir()}
    sheet_before = iio.imread(first.sheet)
    again = sweep.run(PRESET, ["wind.speed=-4,4"], **common)
    assert len(calls) == 2 and again.rendered == [] and sorted(again.cached) == sorted(first.rendered)
    assert {p.name: p.stat().st_mtime_ns for p in cache.iterdir()} == stamps
    assert np.array_equal(iio.imread(again.sheet), sheet_before)
    changed = sweep.run(PRESET, ["wind.speed=-4,6"], **common)
    assert calls[2:] == [("wind.speed=6",)]  # only the new value is rendered
    assert changed.cached == [first.keys[0]] and changed.rendered == [changed.keys[1]] != [first.keys[1]]
    assert all(p.stat().st_mtime_ns == stamps[p.name] for p in cache.iterdir() if p.name in stamps)
    flat = params.as_flat_dict(effects.parameters(PRESET, sets=["wind.speed=-4"]))
    preset = effects.get(PRESET)
    assert caching.key(preset, flat, 0, "still", 6, SIZE, 30.0)[0] == first.keys[0]
    for changed_input in [
        (1, "still", 6, SIZE, 30.0),
        (0, "still", 7, SIZE, 30.0),
        (0, "animation", 6, SIZE, 30.0),
        (0, "still", 6, (96, 48), 30.0),
        (0, "still", 6, SIZE, 24.0),
    ]:
        assert caching.key(preset, flat, *changed_input)[0] != first.keys[0]


def test_an_inline_sweep_retunes_its_value_variants_and_equals_fresh_renders_bit_for_bit(tmp_path, monkeypatch):
    from fx import runtime

    done = []  # (result, kernels compiled by its job)
    real = engine.render_job

    def counted(job):
        before = runtime.kernels_compiled()
        result = real(job)
        done.append((result, runtime.kernels_compiled() - before))
        return result

    monkeypatch.setattr(engine, "render_job", counted)
    cache, frames = tmp_path / "cache", 5
    report = sweep.run(
        PRESET,
        ["wind.speed=-4,4", "splash.count=2,3"],  # splash.count sets the layout: the jobs are grouped by it
        seeds="0,1",
        frames=frames,
        animate=True,
        size=SIZE,
        out=tmp_path / "s.png",
        cache_dir=cache,
        workers=0,
    )
    assert report.failures == {} and len(report.rendered) == 8
    assert [r.retuned for r, _ in done] == [False, True, True, True] * 2  # the first of each layout builds
    assert all(kernels == 0 for r, kernels in done if r.retuned)
    assert jobs.kept_effect() is None  # an inline sweep gives its last effect's pools back
    renderer = render.renderer_for(*SIZE)
    for variant, key in zip(report.variants, report.keys):
        effect = effects.build(PRESET, sets=variant.sets, seed=variant.seed)  # a fresh build each
        reference = []
        for _ in range(frames):
            effect.scene.advance()
            reference.append(renderer.render(effect.scene, effect.view))
        with np.load(cache / f"{key}.npz") as stored:
            np.testing.assert_array_equal(stored["frames"], np.stack(reference), err_msg=str(variant))


def test_a_warm_process_rebuilds_for_another_layout_frame_rate_or_preset():
    def job(preset, sets, fps=30.0, seed=0):
        return jobs.Job("k", preset, sets, seed, fps, SIZE, 2, False)

    try:
        kinds = [
            jobs.render_job(j).retuned
            for j in (
                job(PRESET, ("wind.speed=1",)),
                job(PRESET, ("wind.speed=2",), seed=3),  # values and seed: re-tuned
                job(PRESET, ("wind.speed=2", "splash.count=6")),  # a layout parameter: built
                job(PRESET, ("wind.speed=2", "splash.count=6"), fps=24.0),  # another frame rate: built
                job("dust", ()),  # another preset: built
                job("dust", ("motes.life=4",)),
            )
        ]
    finally:
        jobs.release_warm_effect()
    assert kinds == [False, True, False, False, False, True]
    bad = jobs.render_job(job(PRESET, ("wind.speed=nan",)))
    assert bad.error and not bad.retuned


def test_without_the_extra_it_says_how_and_runs_one_after_another(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` now raises ImportError
    out = tmp_path / "s.png"
    code = cli.main(
        ["sweep", PRESET, "--set", "wind.speed=1,2", "--frames", "2", "--size", f"{SIZE[0]}x{SIZE[1]}", "-o", str(out)]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert captured.err.strip() == (
        "fx: note: the cluster extra is not installed, so the 2 jobs run one after "
        "another in this process; pip install 'fx[cluster]' to run them in parallel"
    )
    assert "rendered 2 on this process, one after another" in captured.out and out.exists()
    assert (
        cli.main(["sweep", PRESET, "--frames", "2", "--cluster", "tcp://127.0.0.1:8786", "-o", str(tmp_path / "t.png")])
        == 2
    )
    assert "--cluster needs the cluster extra (Dask distributed): pip install 'fx[cluster]'" in capsys.readouterr().err


def test_an_unreachable_cluster_is_one_line_and_no_file(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT_S", 1)
    out = tmp_path / "s.png"
    assert (
        cli.main(
            [
                "sweep",
                PRESET,
                "--frames",
                "2",
                "--size",
                "32x32",
                "--no-cache",
                "--cluster",
                "tcp://127.0.0.1:9",
                "-o",
                str(out),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "--cluster 'tcp://127.0.0.1:9' cannot be reached" in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_of_your_own_effect_file_is_cached_on_its_source(tmp_path, monkeypatch):
    calls = []
    real = engine.render_job
    monkeypatch.setattr(engine, "render_job", lambda job: calls.append(job.preset) or real(job))
    effect = tmp_path / "my_rain.py"
    source = Path(effects.__file__).with_name("rain.py").read_text().replace('name="rain"', 'name="my_rain"')
    effect.write_text(source)
    common = dict(seeds="0", frames=3, size=SIZE, out=tmp_path / "s.png", cache_dir=tmp_path / "cache", workers=0)
    first = sweep.run(str(effect), ["wind.speed=-4,4"], **common)
    assert first.failures == {} and len(first.rendered) == 2 and calls == [str(effect.resolve())] * 2
    assert sweep.run(str(effect), ["wind.speed=-4,4"], **common).rendered == []  # the same file: from the cache
    effect.write_text(source.replace("COOL = ((0.55", "COOL = ((0.95"))  # an edit that changes the look
    edited = sweep.run(str(effect), ["wind.speed=-4,4"], **common)
    assert len(edited.rendered) == 2 and edited.cached == []  # not served stale
