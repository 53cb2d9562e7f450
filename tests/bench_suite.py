"""The speed-vs-error report's numeric core (no matplotlib, no timing asserted): order estimates,
the analytic contact reference, the stability theory and a measured threshold, the per-preset
chooser, and that every preset's default integrator is the cheapest that meets its tolerance."""

import math
import subprocess
import sys

import numpy as np
import pytest

import effects
import fx
from fx import cli
from fx.bench import accuracy, baselines, presets, problems, summaries
from fx.bench.presets import Candidate


def test_orders_of_exact_power_laws_and_the_rounding_floor():
    substeps = [1, 2, 4, 8, 16]
    errors = [3.0 * (1.0 / s) ** 4 for s in substeps]
    assert problems.local_orders(substeps, errors) == pytest.approx([4.0] * 4)
    # below the floor the halvings are rounding, not truncation: the estimate stops before them
    errors[-1] = errors[-2] * 0.9
    assert problems.measured_order(substeps, errors, floor=errors[-1] * 1.01) == pytest.approx(4.0)
    assert math.isnan(problems.local_orders([1, 2], [math.inf, 1.0])[0])


def test_contact_reference_matches_a_fine_integration_and_the_restitution_formula():
    contact = problems.Contact()
    m, k, c, g = contact.m, contact.k, contact.damping, problems.G
    h = 2e-5
    y, v, t, samples = contact.y0, 0.0, 0.0, []
    frames = np.arange(1, contact.frames + 1) / problems.FPS
    for target in frames:  # symplectic Euler at h = 2e-5 s (contact time 31 ms): first order, error ~ v h
        while t < target - 1e-12:
            a = -g + ((-k * y - c * v) / m if y < 0 else 0.0)
            v += h * a
            y += h * v
            t += h
        samples.append(y)
    np.testing.assert_allclose(contact.exact()[:, 0, 1], samples, atol=1e-3)
    zeta = contact.zeta
    restitution = contact.trajectory(np.array([1.0]))[2]
    assert restitution == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=0.02)


def test_theory_boundary_is_the_closed_form_for_symplectic_euler():
    h, gammas = 1 / 30, np.array([0.1, 10.0, 50.0])
    expected = np.sqrt(4 - 2 * h * gammas) / h  # h^2 w^2 + 2 h g = 4
    np.testing.assert_allclose(accuracy.theory_boundary("symplectic_euler", h, gammas), expected, rtol=1e-6)
    # RK4 undamped: h w = 2 sqrt 2
    assert accuracy.theory_boundary("rk4", h, [1e-9])[0] == pytest.approx(2 * math.sqrt(2) / h, rel=1e-6)


def test_a_bank_of_springs_measures_the_symplectic_euler_threshold():
    h = 1 / 30
    omega = np.geomspace(1.5, 2.5, 60) / h  # h omega from 1.5 to 2.5, 0.9 % apart
    bank = accuracy.StabilityBank("spring", "symplectic_euler", omega, 0.0, h)
    measured = accuracy.stable_threshold(omega, h, bank.bounded(1, accuracy.STEPS))
    assert 2.0 / 1.01 <= measured <= 2.0  # the last stable grid point below h omega = 2


class _FakeSearch:
    """Candidates and errors given directly (the chooser's logic without simulations)."""

    name, tolerance = "fake", 1.0

    def __init__(self, table):
        self.table = table  # integrator -> [(substeps, auto, cost, error)]

    def candidates(self, integrator):
        return [Candidate(integrator, s, auto, cost) for s, auto, cost, _ in self.table.get(integrator, [])]

    def error(self, integrator, substeps):
        return next(e for s, _, _, e in self.table[integrator] if s == substeps)


def test_chooser_takes_the_cheapest_that_meets_the_tolerance_and_breaks_ties_by_error():
    search = _FakeSearch(
        {
            "euler": [(1, True, 1, 5.0), (2, False, 2, 0.9)],
            "symplectic_euler": [(1, True, 1, 3.0), (2, False, 2, 0.5), (4, False, 4, 0.1)],
            "rk4": [(1, True, 4, 1e-3)],
        }
    )
    best, rows = presets.choose(search)
    assert (best.integrator, best.substeps) == ("symplectic_euler", 2)  # cost 2; ties with euler x 2 (0.9)
    assert max(r["cost"] for r in rows) == 2  # nothing dearer was run
    assert presets.choose(_FakeSearch({"euler": [(1, True, 1, 2.0)]}))[0] is None


def test_equal_error_interpolates_cost_on_log_log_axes():
    rows = [
        dict(problem="p", integrator="a", error=e, frame_ms=t, evaluations=w)
        for e, t, w in ((1e-2, 1.0, 10), (1e-4, 100.0, 1000))
    ]
    at = summaries.equal_error(rows, "p", 1e-3)
    assert at["a"]["frame_ms"] == pytest.approx(10.0) and at["a"]["evaluations"] == pytest.approx(100.0)
    assert summaries.equal_error(rows, "p", 1e-6) == {}


@pytest.mark.parametrize("name", effects.names())
def test_preset_default_is_the_cheapest_integrator_meeting_its_tolerance(name):
    # the full search is in `fx bench`; here: the default meets its tolerance, and for every
    # integrator the dearest candidate that is cheaper (or as cheap, for another integrator) does
    # not do better. With errors falling as substeps rise, nothing cheaper meets the tolerance.
    search = presets.PresetAccuracy(name)
    default = presets.default_choice(search)
    error = search.error(default.integrator, default.substeps)
    assert error <= search.tolerance, (default, error)
    for other in presets.next_cheaper(search, default):
        other_error = search.error(other.integrator, other.substeps)
        if other.cost < default.cost:
            assert other_error > search.tolerance, (other, other_error)
        else:
            assert other_error >= error, (other, other_error, error)


def test_fx_bench_refuses_an_output_folder_whose_parent_is_missing(tmp_path, capsys):
    assert cli.main(["bench", "-o", str(tmp_path / "missing" / "bench"), "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("fx: error:") and "does not exist" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "missing").exists()


def test_fx_bench_arch_gpu_without_a_gpu_is_one_clear_line(tmp_path):
    import os

    probe = subprocess.run(
        [sys.executable, "-c", "import fx; print(fx.init(arch='gpu').backend)"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    if probe.stdout.strip() not in ("x64", "arm64"):
        pytest.skip("this machine has a GPU backend")
    out = tmp_path / "bench"
    done = subprocess.run(
        [sys.executable, "-m", "fx", "bench", "--arch", "gpu", "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, CI="1"),
    )
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if line.startswith("fx: error")]
    assert len(lines) == 1 and "no CUDA, Vulkan or Metal" in lines[0], done.stderr
    assert not out.exists()


def test_the_throughput_variants_do_the_same_work():
    # engine, hand kernel and NumPy must compute the same step for their speeds to compare
    n, steps = 1000, 5
    engine = baselines.engine_simulation(n)
    hand, numpy_step = baselines.HandKernel(n), baselines.NumpyStep(n)
    for _ in range(steps):
        engine.step()
        hand.step()
        numpy_step.step()
    state = engine.state()
    for pos, vel in ((hand.x.to_numpy(), hand.v.to_numpy()), (numpy_step.x, numpy_step.v)):
        np.testing.assert_allclose(state["pos"], pos, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(state["vel"], vel, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(state["age"], steps * baselines.H, rtol=1e-6)
    assert hand.flagged[None] == 0


def test_python_m_fx_bench_is_fx_bench_and_bad_input_is_one_line(tmp_path):
    out = tmp_path / "bench"
    for command in (
        ["-m", "fx.bench", "step", "--particles", "0"],
        ["-m", "fx", "bench", "step", "--particles", "0"],
        ["-m", "fx.bench", "-o", str(out), "step"],
        ["-m", "fx.bench", "nonsense"],
        ["-m", "fx.bench", "plots", str(tmp_path / "missing")],
        ["-m", "fx.bench", "sweep", "--size", "8x8"],
        ["-m", "fx.bench", "encode", "--frames", "0"],
        ["-m", "fx.bench", "encode", "--presets", "fireworks,firework"],
        ["-m", "fx.bench", "host", "--warm", "0"],
        ["-m", "fx.bench", "host", "--presets", "snow"],
        ["-m", "fx.bench", "latency", "--repeats", "0"],
        ["-m", "fx.bench", "latency", "--presets", "rain,rian"],
        ["-m", "fx.bench", "latency", "--frames", "x"],
        ["-m", "fx.bench", "sweep", "--only", "both"],
    ):
        done = subprocess.run([sys.executable, *command], capture_output=True, text=True, timeout=120, cwd=tmp_path)
        assert done.returncode == 2, (command, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("fx: error:"), (command, done.stderr)
        assert list(tmp_path.iterdir()) == [], command


def test_fx_bench_step_prints_its_table(capsys):
    assert cli.main(["bench", "step", "--particles", "1000", "--steps", "2", "--repeats", "2"]) == 0
    out = capsys.readouterr().out
    assert "hand, no NaN test" in out and "engine / numpy speed" in out


def test_render_throughput_extras_add_rows_and_the_numpy_splats_agree():
    from fx.bench import speed

    rows = speed.render_throughput(1, n=2000, extras=True)
    cases = [(r["case"], r["variant"]) for r in rows]
    report_cases = [(r["case"], r["variant"]) for r in speed.render_throughput(1, n=2000)]
    assert [c for c in cases if c in report_cases] == report_cases  # the report's rows, in its order
    assert ("points, nearest pixel", "numpy, index precomputed") in cases and cases[-1][0].startswith("full frame")
    assert "nearest splat / numpy" in "\n".join(speed.render_table(rows))
    fx.init()
    pool = fx.Particles(capacity=500)
    pool.add(pos=np.random.default_rng(0).uniform(-3, 3, (500, 3)))
    splat = baselines.NumpySplat(pool.state()["pos"], speed.CAMERA, speed.RENDER_SIZE)
    np.testing.assert_array_equal(splat.nearest(), splat.accumulate(splat.nearest_index()))
    assert 0 < splat.nearest()[:, 0].sum() <= 500


def test_fx_bench_encode_prints_every_writer_the_palettes_and_the_bloom(capsys):
    args = ["bench", "encode", "--frames", "2", "--warm", "1", "--repeats", "1", "--presets", "rain"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    for case in ("gif", "gif, Pillow per frame (before)", "png", "webp", "palette: render.palette"):
        assert f"rain       {case} " in out, case
    assert "as fast" in out and "rain       " in out.split("Bloom")[1]


def test_the_report_reads_the_encoding_rows_and_judges_its_targets():
    from types import SimpleNamespace

    from fx.bench import report_text

    def row(preset, case, fmt, ms, psnr):
        return dict(preset=preset, case=case, format=fmt, ms=ms, ms_min=ms, ms_max=ms, mb=1.0, psnr=psnr, frames=60)

    rows = [
        row("rain", "palette: Pillow per frame", "palette", 20.0, float("inf")),
        row("rain", "palette: render.palette", "palette", 2.0, float("inf")),  # both exact: no loss
        row("dust", "palette: Pillow per frame", "palette", 20.0, 50.0),
        row("dust", "palette: render.palette", "palette", 5.0, 49.6),  # 4x as fast: not met
        row("dust", "gif", "gif", 6.0, 49.6),
        row("dust", "png, zlib 6 (before)", "png", 15.0, float("inf")),
    ]
    blooms = [
        dict(preset="rain", bloom=0.25, render_ms=10.0, bloom_ms=1.5, share=0.15),
        dict(preset="hair", bloom=0.0, render_ms=10.0, bloom_ms=0.0, share=0.0),
    ]
    d = SimpleNamespace(encode=rows, bloom=blooms, meta=dict(quick=False))
    palette_target, bloom_target = report_text.encoding_targets(d)
    assert palette_target[1] == "4.0x at the least (dust); PSNR -0.40 dB at the least (dust)"
    assert palette_target[2] == "NOT met" and bloom_target[1:] == ["0.15 at the most (rain)", "met"]
    text = "\n".join(report_text.encoding(d))
    assert (
        "| rain | 20, exact | 2, exact |" in text
        and "| dust | 20, 50.0 dB | 5, 49.6 dB | - -> 6, 49.6 dB | 15 -> -" in text
    )
    assert "| hair | off |" in text


def test_fx_bench_host_splits_a_frame_and_judges_the_host_target(capsys):
    from fx.bench import host

    assert cli.main(["bench", "host", "--frames", "3", "--warm", "2", "--presets", "dust"]) == 0
    line = next(row for row in capsys.readouterr().out.splitlines() if row.startswith("dust"))
    wall, kernels, work, launches = (float(v) for v in line.split()[1:5])
    assert kernels <= wall and launches >= 1 and work > 0  # kernel time lies within the frame's wall time
    rows = [{"preset": "a", "wall_ms": 3.0, "kernel_ms": 0.5, "host_ms": 2.5, "launches": 9}]
    rows.append({"preset": "b", "wall_ms": 3.0, "kernel_ms": 2.0, "host_ms": 1.0, "launches": 2})
    lines = host.table(rows)
    assert lines[1].endswith("NOT met") and lines[2].endswith(": met")


def test_the_launch_clock_counts_every_launch_and_gives_the_program_back():
    import taichi as ti
    from taichi.lang import impl

    from fx.bench import host

    fx.init()
    before = impl.get_runtime().prog
    pool = fx.Particles(8)
    with host.launch_clock() as clock:
        pool.add(np.zeros((3, 3)))
        pool.retire(pool.state()["id"][:1])
        ti.sync()
    assert clock.launches == 3  # the write, the rows of state(), the retire
    assert impl.get_runtime().prog is before and pool.count == 2


def test_fx_bench_latency_prints_every_part_cold_and_warm(capsys):
    from fx.bench import latency

    assert cli.main(["bench", "latency", "--presets", "rain", "--repeats", "1", "--frames", "2"]) == 0
    out = capsys.readouterr().out
    first = out.split("Time to the first frame")[1].split("End to end")[0]
    for part in (*latency.FIRST_PARTS, "kernels", "to IR", "exit", "bound by"):
        assert part in first.splitlines()[2], part
    cold, warm = (line.split() for line in first.splitlines()[3:5])
    assert cold[:2] == ["rain", "cold"] and warm[:2] == ["rain", "warm"] and int(cold[9]) > 0  # kernels compiled
    end = out.split("End to end")[1].split("Re-tune")[0].splitlines()
    for part in (*latency.RENDER_PARTS, "wall", "floor", "x floor", "bound by"):
        assert part in end[1], part
    assert end[2].split()[:2] == ["rain", "2"] and end[2].split()[-1] in latency.RENDER_PARTS
    tune = out.split("Re-tune")[1].split("Targets:")[0].splitlines()
    assert tune[2].split()[:3] == ["rain", "wind.speed=-2.0", "2"] and tune[2].split()[-1] == "0"  # no kernel
    targets = out.split("Targets:")[1]
    assert (
        "<= 5x the floor, every preset" in targets
        and "compiles no kernel, every preset: 0 on every preset: met" in targets
    )
    assert "fewer frames than the defaults" in targets


def test_every_latency_change_is_a_value_of_its_preset():
    from fx.bench import latency_probe
    from fx.params import leaves

    assert sorted(latency_probe.CHANGES) == effects.names()
    for name, change in latency_probe.CHANGES.items():
        preset = effects.get(name)
        layout = {leaf.name for leaf in leaves(preset.params) if leaf.layout}
        assert not layout & set(change), name
        assert fx.params.as_flat_dict(preset.parameters(change)) != fx.params.as_flat_dict(preset.parameters())


def _latency_rows():
    """Synthetic latency rows: two runs of two presets; rain is slow against the floor and compiles."""

    def first(name, cache, materialise):
        parts = dict(python=0.02, import_=0.5, init=0.1, build=0.01, materialise=materialise, first_frame=0.03)
        row = {f"{k.rstrip('_')}_s": v for k, v in parts.items()}
        return dict(row, preset=name, cache=cache, kernels=19, to_ir_s=0.4, exit_s=0.1, total_s=sum(parts.values()))

    def end(name, wall, floor):
        split = dict(startup_s=1.0, build_s=0.2, simulate_s=1.0, render_s=wall - 3.2, encode_s=1.0)
        return dict(preset=name, frames=90, floor_s=floor, wall_s=wall, **split)

    def tune(name, first_s, retune_s, kernels):
        return dict(
            preset=name,
            frames=90,
            first_s=first_s,
            retune_s=retune_s,
            retune_only_s=0.002,
            kernels=kernels,
            change="wind.speed=-2.0",
        )

    return {
        "first": [first(n, c, m) for n in ("fireworks", "rain") for c, m in (("cold", 3.0), ("warm", 1.0))] * 2,
        "render": [
            end("fireworks", 3.9, 1.0),
            end("fireworks", 4.1, 1.0),
            end("rain", 6.0, 1.0),
            end("rain", 6.0, 1.2),
        ],
        "retune": [tune("fireworks", 4.0, 0.8, 0), tune("fireworks", 4.0, 1.2, 0), tune("rain", 3.0, 0.6, 1)] * 1,
    }


def test_the_report_reads_the_latency_rows_and_judges_its_targets():
    from types import SimpleNamespace

    from fx.bench import latency, report_text

    d = SimpleNamespace(latency=_latency_rows(), variants=[], meta=dict(quick=False))
    fireworks, every, ratio, kernels, _ = report_text.latency_targets(d)
    assert fireworks[1:] == ["4.0x", "met"]  # the median of 3.9 and 4.1 over a floor of 1.0
    assert every[1:] == ["5.5x at the most against its bound (rain, 5x)", "NOT met"]  # 6.0 over the median floor 1.1
    assert ratio[1:] == ["0.25 at the most (fireworks)", "met"]
    assert kernels[1:] == ["rain 1 compiled", "NOT met"]
    text = "\n".join(report_text.latency_section(d))
    assert (
        "| fireworks | cold | 0.020 | 0.500 | 0.100 | 0.010 | 3.000 | 0.030 | 3.66 | 19 | 0.40 | materialise |" in text
    )
    assert "| rain | 90 | 1.00 | 0.20 | 1.00 | 2.80 | 1.00 | 6.00 | 1.10 | 5.5x | render |" in text
    assert "| rain | `wind.speed=-2.0` | 90 | 3.00 | 0.60 | 0.002 | 0.20 | 1 |" in text
    quick = report_text.latency_targets(SimpleNamespace(latency=_latency_rows(), variants=[], meta=dict(quick=True)))
    assert quick[0][2] == "met (fewer frames than the defaults; the full report judges this)"
    assert latency.targets(
        latency.render_summary(_latency_rows()["render"][2:]), [dict(preset="rain", ratio=0.3, kernels=0)]
    )[0][0].startswith("`fx render PRESET` <= 5x")  # without fireworks: no fireworks row


def test_hair_is_judged_against_its_own_bound_of_12x_the_floor():
    from fx.bench import latency

    def row(name, ratio):
        return dict(preset=name, ratio=ratio)

    tunes = [dict(preset="rain", ratio=0.3, kernels=0)]
    within = latency.targets([row("rain", 4.9), row("hair", 11.5)], tunes)[0]
    assert within == [
        "`fx render PRESET` <= 5x the floor, every preset, hair 12x",
        "4.9x at the most against its bound (rain, 5x)",  # 4.9 / 5 is nearer its bound than 11.5 / 12
        "met",
    ]
    assert latency.targets([row("rain", 4.0), row("hair", 12.5)], tunes)[0][1:] == [
        "12.5x at the most against its bound (hair, 12x)",
        "NOT met",
    ]
    assert latency.targets([row("rain", 5.1), row("hair", 6.0)], tunes)[0][2] == "NOT met"


def test_fx_bench_sweep_variants_prints_every_variant_and_which_re_tuned(capsys):
    args = ["bench", "sweep", "--only", "variants", "--frames", "2", "--repeats", "1", "--size", "32x24"]
    assert cli.main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [line.split() for line in lines if line.startswith(("values ", "layout "))]
    # "values  drag=0.8  seed 0  job  re-tuned ...": the first job builds; the rest re-tune
    assert [r[:4] + r[5:6] for r in rows[:2]] == [["values", "drag=0.8", "seed", "0", "no"]] + [
        ["values", "drag=0.8", "seed", "1", "yes"]
    ]
    assert all(r[5] == "yes" for r in rows[1:8]) and len(rows) == 16
    assert [r[5] for r in rows[8:]] == ["no", "yes"] * 4  # burst.count sets the layout: each count builds
    assert lines[-1].startswith("Target: a re-tuned sweep variant (value-only, warm worker) <= 1.2x")


def test_the_report_judges_the_sweep_variants_target_from_rows():
    from types import SimpleNamespace

    from fx.bench import report_text, sweep_variants

    def row(sweep, variant, retuned, job, own):
        return dict(
            sweep=sweep,
            variant=variant,
            sets="",
            retuned=retuned,
            frames=60,
            job_s=job,
            rebuilt_s=2 * own,
            own_s=own,
            ratio=job / own,
            rebuilt_ratio=2.0,
        )

    rows = [row("values", "drag=0.8  seed 0", False, 3.0, 1.0), row("values", "drag=0.8  seed 1", True, 1.1, 1.0)]
    met = ["1.10x at the most (drag=0.8  seed 1; 1 of 2 re-tuned, median 1.10x)", "met"]
    assert sweep_variants.target(rows)[1:] == met
    rows.append(row("values", "drag=1.3  seed 0", True, 1.3, 1.0))  # 1.3x: not met
    rows.append(row("layout", "count=100  seed 0", False, 9.0, 1.0))  # the layout sweep is not judged
    unmet = ["1.30x at the most (drag=1.3  seed 0; 2 of 3 re-tuned, median 1.20x)", "NOT met"]
    assert sweep_variants.target(rows)[1:] == unmet
    assert sweep_variants.target(rows[:1])[1:] == ["no re-tuned variant", "NOT met"]
    d = SimpleNamespace(latency=_latency_rows(), variants=rows, meta=dict(quick=False))
    assert report_text.latency_targets(d)[-1] == sweep_variants.target(rows)
    text = "\n".join(report_text.latency_section(d))
    assert "| values | drag=1.3  seed 0 | yes | 1.300 | 2.000 | 1.000 | 1.30x | 2.00x |" in text


def test_fx_bench_strands_times_the_solver_beside_a_plain_kernel(capsys):
    assert cli.main(["bench", "strands", "--strands", "40", "--nodes", "8", "--repeats", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split("  ")[1].strip(): line for line in lines[1:4]}
    assert set(rows) == {"fx.FollowTheLeader, no bend", "fx.FollowTheLeader, bend", "plain FTL kernel"}
    for line in rows.values():  # every one holds its segments' lengths, the solver as the plain kernel
        assert float(line.rsplit("largest stretch ", 1)[1]) < 1e-5
    assert "1.00x plain" in rows["plain FTL kernel"] and lines[4].startswith("  bend: ")
