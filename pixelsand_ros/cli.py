"""The ``pixelsand`` command line: render a scene, benchmark the backends."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from . import images
from .config import BACKEND_CHOICES, BACKENDS, PRECISIONS
from .display import WALL_COLOR, SpeedLines, WallPaint
from .scenes import SceneRunner, load_scene
from .simulation import GLUnavailableError, Simulation


# -- render -------------------------------------------------------------------
def _render(args: argparse.Namespace) -> dict:
    if args.stamp_origin is not None and Path(args.out).suffix.lower() != ".mcap":
        raise ValueError("--stamp-origin applies to .mcap recordings only")
    if args.sheet and Path(args.out).suffix.lower() != ".png":
        raise ValueError(f"--sheet writes one PNG: --out must end in .png, got {args.out}")
    scene = load_scene(args.scene)
    changes = {k: v for k, v in (("backend", args.backend), ("precision", args.precision),
                                 ("seed", args.seed), ("threads", args.threads)) if v is not None}
    scene = scene.with_config(**changes)
    out = Path(args.out)
    frames: list[np.ndarray] = []
    lines = SpeedLines(args.speed_lines)
    recorder = None
    if out.suffix.lower() == ".mcap":
        from .images.recording import Recorder
        recorder = Recorder(out, time.time() if args.stamp_origin is None else args.stamp_origin)
    from . import backends
    if backends.choose(scene.config).name == "cpu" and not backends.compiled_ready(scene.config):
        print("pixelsand: compiling the CPU step for this feature set (first start; `pixelsand warm` does it "
              "ahead)", file=sys.stderr, flush=True)
    with Simulation(scene.config) as sim:    # (it waits for the compile: a render is one batch of work)
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        start_count = sim.particle_count()
        started = time.perf_counter()
        walls = WallPaint()
        for _ in range(args.frames):
            runner.advance(1.0 / args.fps)
            shown = lines.apply(sim.read_image())
            walls.follow(sim, WALL_COLOR)    # walls and bodies as the node draws them (wall_color's default)
            walls.apply(shown)
            if recorder is not None:
                recorder.write(sim.sim_time, shown, sim.read_speed())
            else:
                frames.append(images.on_background(shown))
        wall = time.perf_counter() - started
        stats = {"scene": scene.name, "backend": sim.backend_name, "backend_reason": sim.backend_reason,
                 "threads": sim.threads, "precision": sim.config.precision,
                 "width": sim.width, "height": sim.height, "frames": args.frames,
                 "steps": sim.steps, "sim_seconds": round(sim.sim_time, 4),
                 "particles_start": start_count, "particles_end": sim.particle_count(),
                 "steps_per_s": round(sim.steps / wall, 2) if wall > 0 else None,
                 "wall_s": round(wall, 3)}
    if recorder is not None:
        recorder.close()
        stats["out"] = str(out)
    else:
        stats["out"] = _write_frames(out, frames, args.fps, args.sheet)
    return stats


def _sheet(frames: list[np.ndarray], count: int, gap: int = 4) -> np.ndarray:
    """``count`` frames spread evenly from the first to the last, side by side on white."""
    picks = [frames[round(i * (len(frames) - 1) / max(1, count - 1))] for i in range(count)]
    h, w = picks[0].shape[:2]
    sheet = np.full((h, count * w + (count - 1) * gap, 3), 255, np.uint8)
    for i, f in enumerate(picks):
        sheet[:, i * (w + gap):i * (w + gap) + w] = f
    return sheet


def _write_frames(out: Path, frames: list[np.ndarray], fps: float, sheet: int = 0) -> str:
    from PIL import Image
    if sheet:
        out.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(_sheet(frames, sheet), "RGB").save(out)
        return str(out)
    if out.suffix.lower() == ".gif":
        out.parent.mkdir(parents=True, exist_ok=True)
        pics = [Image.fromarray(f, "RGB") for f in frames]
        pics[0].save(out, save_all=True, append_images=pics[1:], duration=round(1000 / fps), loop=0)
        return str(out)
    if out.suffix.lower() == ".png":   # the last frame only
        out.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(frames[-1], "RGB").save(out)
        return str(out)
    out.mkdir(parents=True, exist_ok=True)   # a folder: every frame
    for i, f in enumerate(frames):
        Image.fromarray(f, "RGB").save(out / f"frame_{i:04d}.png")
    return str(out)


# -- show ---------------------------------------------------------------------
def _show(args: argparse.Namespace) -> int:
    from .show import load_show
    show = load_show(args.file)
    if args.check:
        print("\n".join(str(event) for event in show.events) or "(no events)")
        return 0
    from .ros.show_player import ShowError, play    # (rclpy only here: checking needs no ROS)
    try:
        play(show, args.node or show.node or "/pixelsand", args.wait)
    except ShowError as exc:
        print(f"pixelsand: show stopped: {exc}", file=sys.stderr)
        return 1
    return 0


# -- bench --------------------------------------------------------------------
def _bench(args: argparse.Namespace) -> dict:
    from .backends.cpu import BYTES_PER_CELL_STEP
    from .tools import bench
    sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes.split(",")]
    backends = tuple(args.backends.split(","))
    say = (lambda *a: None) if args.json else (lambda *a: print(*a, file=sys.stderr, flush=True))
    rows = []
    for precision in args.precisions.split(","):
        rows += bench.side_by_side(sizes, args.steps, args.repeats, precision, args.rounds, backends, args.threads,
                                   progress=say)
    result: dict = {"rounds": args.rounds, "repeats": args.repeats, "results": rows}
    for key in ("gl_msteps", "cpu_msteps", "numpy_msteps", "cpu_over_gl", "cpu_over_numpy", "gl_over_numpy"):
        result[key] = {f"{r['size']} {r['precision']}": r[key] for r in rows if key in r}
    if "cpu" in backends:
        triad = bench.in_own_process("triad", threads=args.threads)
        bound = triad["gb_per_s"] * 1e9 / BYTES_PER_CELL_STEP / 1e6
        result["triad"] = triad
        result["bytes_per_cell_step"] = BYTES_PER_CELL_STEP
        result["bandwidth_bound_msteps"] = round(bound, 1)
        result["cpu_share_of_bound"] = {k: round(v / bound, 3) for k, v in result["cpu_msteps"].items()}
        say(f"triad {triad['gb_per_s']} GB/s on {triad['threads']} threads: {BYTES_PER_CELL_STEP} B a cell-step "
            f"bound the CPU backend at {bound:.0f} M cell-steps/s")
        if args.sparse:
            result.update(_sparse_tables(args, say))
    for r in rows:
        say(f"{r['size']:>10} {r['precision']:>5}  " + "  ".join(
            f"{b} {r[b + '_msteps']:8.2f}" for b in backends) + " M cell-steps/s  " + "  ".join(
            f"{k} {r[k]}" for k in ("cpu_over_gl", "cpu_over_numpy") if k in r))
    if args.first_step_runs:
        result["first_step"] = bench.first_steps(args.first_step_runs)
        say("first step from process start: " + ", ".join(f"{k} {v}" for k, v in result["first_step"].items()))
    if args.full:
        result["ceiling"] = bench.dense_vs_ceiling(512, 512, args.steps, args.repeats)
        say(f"ceiling 512x512: step {result['ceiling']['gl_msteps']} vs ceiling "
            f"{result['ceiling']['ceiling_msteps']} M cell-steps/s ({result['ceiling']['share_of_ceiling']:.0%})")
        skipping = [b for b in backends if b != "numpy"]     # (the reference never skips)
        result["sparse"] = {b: bench.sparse_skipping(1024, args.steps, args.repeats, b) for b in skipping}
        result["idle"] = {b: bench.idle_vs_full(512, args.steps, args.repeats, b) for b in skipping}
        for b in skipping:
            for r in result["sparse"][b]:
                say(f"{b} sparse 1024x1024, 5 % falling, the rest {r['rest']}: skipping on "
                    f"{r['steps_per_s_skip_on']} steps/s, off {r['steps_per_s_skip_off']} ({r['speedup']}x)")
            idle = result["idle"][b]
            say(f"{b} 512x512 ms/step: empty {idle['idle_ms']}, settled {idle['settled_ms']}, dense {idle['dense_ms']}")
        result["memory"] = bench.memory()
        say("memory: " + ", ".join(f"{m['precision']} {m['bytes_per_pixel']} B/px (2 GiB: "
                                   f"{m['largest_square_in_2GiB']})" for m in result["memory"]))
    if args.scaling:
        result["scaling"] = bench.scaling([int(v) for v in args.scaling.split(",")], args.steps, args.repeats)
        for r in result["scaling"]:
            say(f"scaling {r['size']:>10}: {r['msteps']} M cell-steps/s")
        if args.plot:
            bench.plot_scaling(result["scaling"], args.plot)
    return result


def _sparse_tables(args: argparse.Namespace, say: Callable[..., None]) -> dict:
    """The CPU backend's cost on sparse workloads at 1920x1080, its fixed cost a step and what the
    angle of repose adds to a step, each in its own process."""
    from .tools import bench
    fixed = bench.in_own_process("fixed_cost", threads=args.threads)
    say(f"fixed cost: a 32x32 step {fixed['small_us']} us, {fixed['share']:.2%} of a dense 512x512 step "
        f"({fixed['dense_512_us']} us; target <= 1 %)")
    sparse = []
    for workload in bench.SPARSE_WORKLOADS:
        sparse.append(bench.in_own_process("sparse_cost", workload=workload, threads=args.threads))
        r = sparse[-1]
        say(f"sparse {r['size']} {workload}: a step costs {r['cost_share']:.3f} of a dense one ({r['sparse_ms']} vs "
            f"{r['dense_ms']} ms); pixels within 2 px of unsettled sand {r['pixel_share']:.3f}; "
            f"target <= {r['target']:.3f} {'met' if r['met'] else 'NOT met'}")
    repose = bench.in_own_process("repose_cost", threads=args.threads)
    dense, block = repose["dense"], repose["collapsing block"]
    say(f"angle of repose: a dense 512x512 step costs {dense['extra_share']:.1%} more with it (from the same "
        f"states {dense['same_state_extra_share']:.1%}; target <= {repose['target']:.0%}), a collapsing block "
        f"{block['extra_share']:.1%} ({block['same_state_extra_share']:.1%})")
    return {"fixed_cost": fixed, "sparse_cpu": sparse, "repose_cost": repose}


# -- warm -------------------------------------------------------------------------
def _warm(args: argparse.Namespace) -> dict:
    from .backends.cpu.warm import warm_all
    from .compile_cache import CACHE
    from .scenes import builtin_scenes
    names = args.scenes.split(",") if args.scenes else builtin_scenes()
    configs = {}
    for name in names:
        scene = load_scene(name)
        for precision in (args.precisions.split(",") if args.precisions else [scene.config.precision]):
            configs[f"{scene.name} {precision}"] = scene.with_config(precision=precision).config
    show = _progress_bar(not args.json, unit="part")
    start = time.perf_counter()
    was_ready = warm_all(list(configs.values()), progress=(lambda done, total: show(done, total, "compiling"))
                         if show else None)
    return {"cache": CACHE.note, "seconds": round(time.perf_counter() - start, 2),
            "configurations": {label: {"was_cached": ready} for label, ready in zip(configs, was_ready)},
            "compiled": was_ready.count(False)}


# -- reports --------------------------------------------------------------------
def _progress_bar(enabled: bool, unit: str = "case"):
    """A progress callback (done, total, label) drawing a tqdm bar on stderr; None when disabled."""
    if not enabled:
        return None
    from tqdm import tqdm
    bars = []    # made at the first call: nothing is drawn for work that never starts

    def show(done: int, total: int, label: str) -> None:
        if not bars:
            bars.append(tqdm(total=total, file=sys.stderr, unit=unit, dynamic_ncols=True))
        bar = bars[0]
        bar.total = total
        bar.set_description(label[:40])
        bar.update(done - bar.n)
        if done == total:
            bar.close()
    return show


#: the accuracy report's sections, each measured on its own (``pixelsand accuracy --measure``)
ACCURACY_SECTIONS = ("cases", "isotropy", "granular")


def _accuracy(args: argparse.Namespace) -> dict:
    from .tools import accuracy, granular, isotropy, reports
    out = Path(args.out)
    if set(args.measure) != set(ACCURACY_SECTIONS):    # the others as they were stored
        results, stored = reports.read_accuracy(out)
        iso, gran = stored.get("isotropy"), stored.get("granular")
    if "cases" in args.measure:
        results = accuracy.sweep(quick=args.quick, cases=args.cases, backends=args.backends,
                                 progress=_progress_bar(not args.json))
    if "isotropy" in args.measure:
        iso = isotropy.measure(quick=args.quick, backends=args.backends)
    if "granular" in args.measure:
        gran = granular.measure(quick=args.quick)
    summary = reports.write_accuracy(results, out, plot=not args.no_plot, isotropy=iso, granular=gran)
    return {"summary": summary, "results": [r.row() for r in results]}


def _stability(args: argparse.Namespace) -> dict:
    from .tools import reports, stability
    outcomes = stability.run_all(quick=args.quick, progress=_progress_bar(not args.json))
    return reports.write_stability(outcomes, Path(args.out))


# -- entry point -----------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pixelsand", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    render = sub.add_parser("render", help="run a scene and write a GIF or PNG frames, print JSON stats")
    render.add_argument("--scene", default="default",
                        help="a built-in scene name or a scene .yaml file (default: %(default)s)")
    render.add_argument("--out", default="out/render.gif",
                        help="a .gif, a .png (last frame), a folder for PNG frames, or a .mcap recording of "
                             "ROS 2 messages (/pixelsand/image and /pixelsand/speed) (default: %(default)s)")
    render.add_argument("--frames", type=_positive_int, default=150, help="frames to render (default: %(default)s)")
    render.add_argument("--fps", type=float, default=30.0, help="frames per simulated second (default: %(default)s)")
    render.add_argument("--backend", choices=BACKEND_CHOICES, help="override the scene's backend (default auto)")
    render.add_argument("--threads", type=int, help="CPU backend: worker threads (default 0: every core)")
    render.add_argument("--precision", choices=PRECISIONS, help="override the scene's precision")
    render.add_argument("--seed", type=int, help="override the scene's seed")
    render.add_argument("--sheet", type=_positive_int, metavar="N",
                        help="write N frames, first to last, side by side into one PNG (--out)")
    render.add_argument("--speed-lines", type=float, default=0.0, metavar="FADE",
                        help="fading trails in [0, 0.99] on the frames only (default: 0, none)")
    render.add_argument("--stamp-origin", type=float, metavar="UNIX_S",
                        help=".mcap: the stamp of simulated time 0, seconds since the epoch (default: now)")

    warm = sub.add_parser("warm", help="compile the CPU backend's step for the shipped scenes (or these) ahead of "
                                       "their first start; quick where it is cached already")
    warm.add_argument("--scenes", metavar="NAMES", help="comma-separated scene names or .yaml files (default: "
                                                        "every built-in scene)")
    warm.add_argument("--precisions", metavar="LIST", help="float,rgba8: each scene in these precisions "
                                                           "(default: the scene's own)")
    warm.add_argument("--json", action="store_true", help="no progress bar; print one JSON object")

    show = sub.add_parser("show", help="play a show file (a timeline of parameter changes and inputs) against a "
                                       "running node")
    show.add_argument("file", help="the show file (YAML; docs/ROS.md, 'Scripting a show')")
    show.add_argument("--node", help="the node's name, e.g. /robot1/sand (default: the file's node:, else "
                                     "/pixelsand)")
    show.add_argument("--wait", type=float, default=30.0, help="seconds to wait for the node (default: %(default)s)")
    show.add_argument("--check", action="store_true", help="check the file and print its events; play nothing")

    params = sub.add_parser("params", help="the node's parameters: the params file or the docs' table")
    params.add_argument("--format", choices=("yaml", "markdown"), default="yaml",
                        help="yaml: config/pixelsand.params.yaml; markdown: docs/ROS.md's table (default: yaml)")

    docs = sub.add_parser("docs", help="rewrite the generated parts of docs/ (parameter table, force reference)")
    docs.add_argument("--root", default=".", help="the repository (default: the current folder)")
    docs.add_argument("--check", action="store_true", help="write nothing; exit 2 if a part is out of date")

    bench = sub.add_parser("bench", help="the backends side by side, each in its own process; bandwidth bound; "
                                         "first step")
    bench.add_argument("--sizes", default="512x512,1920x1080", help="WxH list (default: %(default)s)")
    bench.add_argument("--steps", type=_positive_int, default=40,
                       help="GL and CPU steps per repetition (default: %(default)s; numpy fewer)")
    bench.add_argument("--repeats", type=_positive_int, default=5, help="repetitions; the median is reported")
    bench.add_argument("--rounds", type=_positive_int, default=3,
                       help="rounds alternating between the backends, a process each (default: %(default)s)")
    bench.add_argument("--precisions", default="float,rgba8", help="comma-separated (default: %(default)s)")
    bench.add_argument("--backends", default=",".join(BACKENDS), help="comma-separated (default: %(default)s)")
    bench.add_argument("--threads", type=int, default=0, help="CPU backend threads (default 0: every core)")
    bench.add_argument("--first-step-runs", type=int, default=3,
                       help="processes timed to their first step per backend and cache state; 0: none")
    bench.add_argument("--full", action="store_true",
                       help="also: GL's ceiling at 512x512, sparse 1024x1024 with skipping on/off and idle and settled "
                            "cost (GL and CPU backends), GL memory")
    bench.add_argument("--scaling", metavar="SIDES",
                       help="also M cell-steps/s at these square sides, e.g. 256,512,1024")
    bench.add_argument("--plot", metavar="PNG", help="with --scaling: write the scaling plot here")
    bench.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    bench.add_argument("--no-sparse", dest="sparse", action="store_false",
                       help="leave out the CPU backend's sparse table (1920x1080), its fixed cost a step and the "
                            "angle of repose's cost")

    acc = sub.add_parser("accuracy", help="error against run time on cases with exact answers")
    acc.add_argument("--out", default="docs", help="writes OUT/ACCURACY.md and OUT/accuracy/ (default: %(default)s)")
    acc.add_argument("--quick", action="store_true", help="the default setting on both precisions only")
    acc.add_argument("--cases", nargs="+", choices=["free_fall", "projectile", "drift", "explosion", "collision"])
    acc.add_argument("--backends", nargs="+", choices=BACKENDS, default=list(BACKENDS))
    acc.add_argument("--no-plot", action="store_true", help="skip the matplotlib plot")
    acc.add_argument("--measure", nargs="*", choices=ACCURACY_SECTIONS, default=list(ACCURACY_SECTIONS),
                     metavar="SECTION", help="measure only these sections (%(choices)s; none: only write the "
                                             "report again), the others as OUT/accuracy/results.json holds them")
    acc.add_argument("--json", action="store_true", help="no progress; print the results as one JSON object")

    stab = sub.add_parser("stability", help="stiff and extreme cases with every invariant checked")
    stab.add_argument("--out", default="docs", help="writes OUT/STABILITY.md and OUT/stability.json")
    stab.add_argument("--quick", action="store_true", help="the fast subset, fewer steps")
    stab.add_argument("--json", action="store_true", help="no progress; print the outcome as one JSON object")
    return parser


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--ros-args" in argv:    # (as a launch file's node gets them: ours need none)
        argv = argv[:argv.index("--ros-args")]
    args = build_parser().parse_args(argv)
    try:
        if args.command == "render":
            print(json.dumps(_render(args)))
        elif args.command == "show":
            return _show(args)
        elif args.command == "params":
            from .ros import parameters
            from .scenes import default_scene
            text = parameters.params_file_text if args.format == "yaml" else parameters.markdown_table
            print(text(default_scene()), end="")
        elif args.command == "docs":
            from .tools.reference_docs import update
            stale = update(Path(args.root), check=args.check)
            print(("out of date: " if args.check else "rewrote: ") + ", ".join(stale) if stale else "up to date")
            return 2 if args.check and stale else 0
        elif args.command == "warm":
            result = _warm(args)
            print(json.dumps(result) if args.json else
                  f"{len(result['configurations'])} configurations ready ({result['compiled']} compiled); "
                  f"{result['cache']}")
        elif args.command == "bench":
            result = _bench(args)
            print(json.dumps(result) if args.json else json.dumps(result, indent=1))
        elif args.command == "accuracy":
            result = _accuracy(args)
            print(json.dumps(result) if args.json else json.dumps(result["summary"], indent=1))
        else:
            result = _stability(args)
            print(json.dumps(result) if args.json else
                  ("all cases pass" if result["passed"] else f"FAILED: {', '.join(result['failed'])}"))
            return 0 if result["passed"] else 2
    except (GLUnavailableError, ValueError) as exc:
        print(f"pixelsand: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("pixelsand: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
