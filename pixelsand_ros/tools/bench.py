"""Benchmarks of ``pixelsand bench``: the three backends side by side (each in
its own process), the memory bandwidth that bounds the CPU backend, the first
step's time, the ceiling GL allows, scaling with canvas size, tile skipping,
memory.

Figures are medians of several repetitions, and every ratio is taken against
a baseline measured in the same run (these machines are noisy).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from typing import Callable

import numpy as np

from ..compiled import jit
from ..config import BACKENDS, SimConfig
from ..images import sand
from ..simulation import Simulation

#: the dense scene: this share of the canvas is sand, moving
DENSE_FILL = 0.30


def dense_moving(w: int, h: int, max_speed: float, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """30 % of the canvas filled with sand, every grain moving (|v| up to 0.8·max_speed)."""
    rng = np.random.default_rng(seed)
    mask = rng.random((h, w)) < DENSE_FILL
    speed = rng.uniform(-0.56, 0.56, (h, w, 2)).astype(np.float32) * np.float32(max_speed)
    return sand(h, w, rng, mask), np.where(mask[..., None], speed, 0).astype(np.float32)


def falling_stream(w: int, h: int, share: float = 0.05, seed: int = 1, ground: float = 0.0) -> np.ndarray:
    """A column covering ``share`` of the canvas, falling onto the floor, or
    onto a solid layer of sand ``ground`` of the canvas deep."""
    x = np.arange(w)[None, :]
    y = np.arange(h)[:, None]
    half = max(1, round(w * share / 2))
    stream = (np.abs(x - w // 2) < half) & (y < h * (1 - ground) - 1)
    return sand(h, w, np.random.default_rng(seed), stream | (y >= h * (1 - ground)))


def _median_rate(sim: Simulation, steps: int, repeats: int) -> float:
    """Median steps/s over ``repeats`` runs of ``steps`` steps, synchronised."""
    rates = []
    for _ in range(repeats):
        sim.particle_count()          # flush queued GL work before timing
        t = time.perf_counter()
        sim.step(steps)
        sim.particle_count()          # and wait for this run's
        rates.append(steps / (time.perf_counter() - t))
    return float(np.median(rates))


def step_rate(cfg: SimConfig, image: np.ndarray, speed: np.ndarray | None, steps: int, repeats: int,
              warmup: int = 3, on_first: Callable[[], None] | None = None) -> float:
    """Median steps/s of one configuration on one initial state (after
    ``warmup`` steps: shader compiles, or letting sand settle)."""
    with Simulation(cfg) as sim:
        sim.load_image(image, speed)
        sim.step(warmup)              # shader compile, first touch
        if on_first:
            sim.particle_count()
            on_first()
        return _median_rate(sim, steps, repeats)


def measure(backend: str, width: int, height: int, precision: str, steps: int, repeats: int,
            threads: int = 0) -> dict:
    """In this process: one backend on the dense scene, as :func:`side_by_side` runs it in a
    process of its own: ``steps`` a repetition at 512² and proportionally fewer on larger
    canvases (at least 4); the reference fewer still (it is slow), from the same start."""
    from ..backends import automatic
    n = max(4, steps * 512 * 512 // (width * height)) if backend != "numpy" else \
        max(2, steps * 4096 // (width * height) // 4 + 1)
    image, speed = dense_moving(width, height, 240.0)
    cfg = SimConfig(width=width, height=height, backend=backend, precision=precision, seed=1, threads=threads)
    with Simulation(cfg) as sim:
        used = sim.threads
    rate = step_rate(cfg, image, speed, max(2, n), repeats)
    out = {"backend": backend, "steps_per_s": round(rate, 2), "msteps": round(rate * width * height / 1e6, 3),
           "threads": used}
    if backend == "gl":
        from ..backends.gl import shared_context
        out["renderer"] = str(shared_context().info["GL_RENDERER"])
    else:
        out["auto_would_pick"] = automatic().name
    return out


def in_own_process(function: str, **kwargs) -> dict:
    """``bench.<function>(**kwargs)`` in a new interpreter: its JSON result. A backend's thread
    pool (or llvmpipe's) then never shares a process with another's."""
    code = ("import json, sys\nfrom pixelsand_ros.tools import bench\n"
            f"print(json.dumps(bench.{function}(**json.loads(sys.argv[1]))))")
    done = subprocess.run([sys.executable, "-c", code, json.dumps(kwargs)], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"bench.{function}({kwargs}) failed: {done.stderr.strip()[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def side_by_side(sizes, steps: int, repeats: int, precision: str = "float", rounds: int = 3,
                 backends=BACKENDS, threads: int = 0, progress: Callable[[str], None] = lambda _: None) -> list[dict]:
    """M cell-steps/s of each backend on the dense scene at each size: every backend in its own
    process, ``rounds`` rounds alternating between them, so that drift in the machine's speed
    touches all alike; the medians over the rounds, and their ratios."""
    rows = []
    for w, h in sizes:
        runs: dict[str, list[dict]] = {b: [] for b in backends}
        for r in range(rounds):
            for b in (backends[r % len(backends):] + backends[:r % len(backends)]):
                runs[b].append(in_own_process("measure", backend=b, width=w, height=h, precision=precision,
                                              steps=steps, repeats=repeats, threads=threads))
                progress(f"{w}x{h} {precision} round {r + 1}: {b} {runs[b][-1]['msteps']} M cell-steps/s")
        row = {"size": f"{w}x{h}", "pixels": w * h, "precision": precision}
        for b, results in runs.items():
            row[f"{b}_msteps"] = round(float(np.median([x["msteps"] for x in results])), 3)
            row[f"{b}_rounds"] = [x["msteps"] for x in results]
            if b == "gl":
                row["renderer"] = results[0]["renderer"]
            if b == "cpu":
                row["cpu_threads"] = results[0]["threads"]
        for num, den in (("cpu", "gl"), ("cpu", "numpy"), ("gl", "numpy")):
            if num in runs and den in runs:
                row[f"{num}_over_{den}"] = round(row[f"{num}_msteps"] / row[f"{den}_msteps"], 2)
        rows.append(row)
    return rows


def triad(threads: int = 0, mib: int = 256, repeats: int = 5) -> dict:
    """STREAM-like triad a = b + s·c over three float64 arrays of ``mib`` MiB each, compiled and
    run on ``threads`` threads (the CPU backend's bands run on as many): GB/s, counting 24 B an
    element as STREAM does (reads of b and c, the write of a)."""
    from concurrent.futures import ThreadPoolExecutor

    from ..backends.cpu import available_threads
    n = mib * 2**20 // 8
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    threads = threads or available_threads()
    bounds = [(k * n // threads, (k + 1) * n // threads) for k in range(threads)]
    best = 0.0
    with ThreadPoolExecutor(threads) as pool:
        for _ in range(repeats + 1):    # the first warms up (page faults, compile)
            t = time.perf_counter()
            list(pool.map(lambda lo_hi: triad_part(a, b, c, 3.0, *lo_hi), bounds))
            best = max(best, 24 * n / (time.perf_counter() - t) / 1e9)
    return {"threads": threads, "gb_per_s": round(best, 2), "mib_per_array": mib}


@jit
def triad_part(a, b, c, scale, lo, hi):
    """a = b + scale·c over [lo, hi)."""
    for i in range(lo, hi):
        a[i] = b[i] + scale * c[i]


def first_step(backend: str, cache_dir: str | None = None, runs: int = 3) -> dict:
    """Process start to the default scene's first finished step (interpreter, imports, context
    or compile or cache load, one step), measured from outside; ``cache_dir``: numba's cache."""
    code = ("from pixelsand_ros.scenes import default_scene\nfrom pixelsand_ros.simulation import Simulation\n"
            "scene = default_scene().with_config(backend=%r)\nsim = Simulation(scene.config)\n"
            "sim.load_image(scene.initial_image())\nsim.step()\nsim.particle_count()\nprint('done')\n" % backend)
    env = dict(os.environ, **({"NUMBA_CACHE_DIR": cache_dir} if cache_dir else {}))
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        if done.returncode != 0 or "done" not in done.stdout:
            raise RuntimeError(f"first step on {backend} failed: {done.stderr.strip()[-2000:]}")
        times.append(time.perf_counter() - t)
    return {"backend": backend, "median_s": round(float(np.median(times)), 3), "runs": [round(x, 3) for x in times]}


def first_steps(runs: int = 3) -> dict:
    """The first step's time: GL, the CPU backend with a cold numba cache (compiling the default
    scene's variant) and with the warm cache that leaves."""
    with tempfile.TemporaryDirectory() as cache:
        cold = first_step("cpu", cache, runs=1)
        warm = first_step("cpu", cache, runs=runs)
    return {"gl_s": first_step("gl", runs=runs)["median_s"], "cpu_cold_cache_s": cold["median_s"],
            "cpu_warm_cache_s": warm["median_s"]}


# -- the ceiling: the least work a gather-based step can do -----------------------------
_COPY = """#version 430
layout(local_size_x = 16, local_size_y = 8) in;
layout(binding = 0, rgba32f) readonly uniform image2D a;
layout(binding = 1, rgba32f) writeonly uniform image2D b;
void main() { ivec2 p = ivec2(gl_GlobalInvocationID.xy); imageStore(b, p, imageLoad(a, p)); }
"""
_GATHER9 = """#version 430
layout(local_size_x = 16, local_size_y = 8) in;
layout(binding = 0, rgba32f) readonly uniform image2D a;
layout(binding = 1, rgba32f) writeonly uniform image2D b;
void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    vec4 s = vec4(0);
    for (int dy = -1; dy <= 1; ++dy) for (int dx = -1; dx <= 1; ++dx) s += imageLoad(a, p + ivec2(dx, dy));
    imageStore(b, p, s);
}
"""


def ceiling(w: int, h: int, steps: int, repeats: int) -> float:
    """Steps/s of a chain of one copy and two 9-tap gathers over an RGBA32F
    state of the canvas size: what a gather-based step cannot go below."""
    from ..backends.gl import shared_context
    ctx = shared_context()
    copy, gather = ctx.compute_shader(_COPY), ctx.compute_shader(_GATHER9)
    tex = [ctx.texture((w, h), 4, dtype="f4") for _ in range(2)]
    groups = (-(-w // 16), -(-h // 8))

    def chain() -> None:
        for prog, (src, dst) in ((copy, (0, 1)), (gather, (1, 0)), (gather, (0, 1))):
            tex[src].bind_to_image(0, read=True, write=False)
            tex[dst].bind_to_image(1, read=False, write=True)
            prog.run(*groups)
            ctx.memory_barrier()
    try:
        chain()
        rates = []
        for _ in range(repeats):
            ctx.finish()
            t = time.perf_counter()
            for _ in range(steps):
                chain()
            ctx.finish()
            rates.append(steps / (time.perf_counter() - t))
        return float(np.median(rates))
    finally:
        for obj in (copy, gather, *tex):
            obj.release()


def dense_vs_ceiling(w: int, h: int, steps: int, repeats: int) -> dict:
    """The dense scene's GL step rate beside the ceiling, measured in turns
    (one repetition of each at a time, 2·repeats + 1 pairs) so that drift in
    the machine's speed affects both alike; the share is the median of the
    pairs' ratios."""
    image, speed = dense_moving(w, h, 240.0)
    cfg = SimConfig(width=w, height=h, seed=1, backend="gl")
    pairs = [(step_rate(cfg, image, speed, steps, 1), ceiling(w, h, steps, 1)) for _ in range(2 * repeats + 1)]
    gl, top = (float(np.median(col)) for col in zip(*pairs))
    share = float(np.median([g / c for g, c in pairs]))
    return {"size": f"{w}x{h}", "gl_msteps": round(gl * w * h / 1e6, 3),
            "ceiling_msteps": round(top * w * h / 1e6, 3), "share_of_ceiling": round(share, 3),
            "share_min_max": [round(min(g / c for g, c in pairs), 3), round(max(g / c for g, c in pairs), 3)]}


def scaling(sides, steps_at_512: int, repeats: int, backend: str = "gl") -> list[dict]:
    """M cell-steps/s of the dense scene at growing square canvases: the same
    number of steps up to 512², fewer (at least 2) beyond, so that every size
    times the scene at the same age where it can."""
    rows = []
    for side in sides:
        image, speed = dense_moving(side, side, 240.0)
        n = max(2, min(steps_at_512, steps_at_512 * 512 * 512 // (side * side)))
        rate = step_rate(SimConfig(width=side, height=side, seed=1, backend=backend), image, speed, n, repeats)
        rows.append({"size": f"{side}x{side}", "pixels": side * side, "msteps": round(rate * side * side / 1e6, 3)})
    return rows


#: depth of the settled layer in the sparse case on settled sand (share of the canvas)
SETTLED_GROUND = 0.2


def sparse_skipping(side: int, steps: int, repeats: int, backend: str = "gl") -> list[dict]:
    """A falling stream on 5 % of the canvas with tile skipping on and off,
    the rest of the canvas empty (plain rules), or holding a layer of sand
    that has settled under the rest rule (with sliding) before the timing
    starts."""
    rows = []
    for ground in (0.0, SETTLED_GROUND):
        image = falling_stream(side, side, ground=ground)
        out = {"size": f"{side}x{side}", "covered": 0.05, "rest": "settled sand" if ground else "empty"}
        settle = int(side * ground) + 20    # the rest rule settles a layer a row a step
        for skip in (True, False):
            cfg = SimConfig(width=side, height=side, seed=1, backend=backend, skip_idle=skip, sliding=ground > 0,
                            resting=ground > 0)
            rate = step_rate(cfg, image, None, steps, repeats, warmup=settle if ground else 3)
            out[f"steps_per_s_skip_{'on' if skip else 'off'}"] = round(rate, 2)
        out["speedup"] = round(out["steps_per_s_skip_on"] / out["steps_per_s_skip_off"], 2)
        rows.append(out)
    return rows


#: the sparse workloads of :func:`sparse_cost`, over a settled floor this share of the canvas deep
SPARSE_WORKLOADS = ("falling column", "scattered blasts")
#: what the compiled CPU backend should reach: a step's cost share of a dense step at most this
#: times the share of pixels within 2 px of an unsettled particle, plus the constant (issue #20)
SPARSE_TARGET = (1.5, 0.05)
#: steps between the samples of the pixel share (and between the blasts)
SPARSE_CHUNK = 8


def unsettled_share(sim: Simulation, reach: int = 2) -> float:
    """The share of the canvas within ``reach`` px of an unsettled particle: one whose speed is not
    zero (the rest rule zeroes a resting particle's speed)."""
    from scipy import ndimage
    moving = (sim.read_image()[..., 3] > 0) & np.any(sim.read_speed() != 0, axis=-1)
    return float(ndimage.binary_dilation(moving, np.ones((2 * reach + 1,) * 2, bool)).mean())


def _timed_chunks(sim: Simulation, chunks: int, between: Callable[[int], None]) -> float:
    """Seconds the steps of ``chunks`` chunks of SPARSE_CHUNK steps take, ``between(i)`` (untimed)
    before chunk i and after the last."""
    spent = 0.0
    for i in range(chunks):
        between(i)
        sim.particle_count()
        t = time.perf_counter()
        sim.step(SPARSE_CHUNK)
        sim.particle_count()
        spent += time.perf_counter() - t
    between(chunks)
    return spent


def sparse_cost(workload: str, width: int = 1920, height: int = 1080, steps: int = 48, repeats: int = 3,
                backend: str = "cpu", threads: int = 0) -> dict:
    """A step's cost on a sparse workload against a dense step of the same size and rules (sliding,
    the rest rule), timed in turns, and the share of pixels within 2 px of an unsettled particle
    over the same steps (sampled every SPARSE_CHUNK steps, untimed). The workloads lie on a floor
    SETTLED_GROUND of the canvas deep that has settled before the timing starts: "falling column",
    a column 5 % of the width falling onto it; "scattered blasts", a blast (radius 24 px) into it
    at a random place every SPARSE_CHUNK steps."""
    if workload not in SPARSE_WORKLOADS:
        raise ValueError(f"unknown sparse workload {workload!r}; known: {', '.join(SPARSE_WORKLOADS)}")
    cfg = SimConfig(width=width, height=height, seed=1, backend=backend, sliding=True, resting=True,
                    threads=threads)
    floor = np.arange(height)[:, None] >= height * (1 - SETTLED_GROUND)
    image = falling_stream(width, height, ground=SETTLED_GROUND) if workload == "falling column" else \
        sand(height, width, np.random.default_rng(1), np.broadcast_to(floor, (height, width)))
    rng = np.random.default_rng(2)
    shares: list[float] = []

    def sample(i: int) -> None:
        shares.append(unsettled_share(sparse))
        if workload == "scattered blasts" and i < chunks:
            sparse.explode(float(rng.uniform(0, width)), float(height * (1 - rng.uniform(0, SETTLED_GROUND))),
                           600.0, 24.0)

    chunks = max(1, steps // SPARSE_CHUNK)
    dense_image, dense_speed = dense_moving(width, height, 240.0)
    with Simulation(cfg) as sparse, Simulation(cfg) as dense:
        sparse.load_image(image)
        sparse.step(int(height * SETTLED_GROUND) + 40)    # the rest rule settles the floor a row a step
        dense.load_image(dense_image, dense_speed)
        dense.step(3)
        times = {"sparse": [], "dense": []}
        for _ in range(repeats):
            times["dense"].append(_timed_chunks(dense, chunks, lambda i: None))
            times["sparse"].append(_timed_chunks(sparse, chunks, sample))
    cost = float(np.median(np.array(times["sparse"]) / np.array(times["dense"])))
    share = float(np.mean(shares))
    target = SPARSE_TARGET[0] * share + SPARSE_TARGET[1]
    return {"workload": workload, "size": f"{width}x{height}", "backend": backend, "steps": chunks * SPARSE_CHUNK,
            "dense_ms": round(1e3 * float(np.median(times["dense"])) / (chunks * SPARSE_CHUNK), 3),
            "sparse_ms": round(1e3 * float(np.median(times["sparse"])) / (chunks * SPARSE_CHUNK), 3),
            "cost_share": round(cost, 4), "pixel_share": round(share, 4), "target": round(target, 4),
            "met": cost <= target}


def scene_frames(scene: str = "display", seconds: float = 15.0, fps: float = 30.0, threads: int = 0,
                 backend: str = "cpu") -> dict:
    """A shipped scene played as the node plays it (its emitters, timed explosions and driven bodies,
    ``1/fps`` s a frame), timed frame by frame after its first second: the mean and median wall ms of a
    frame's steps, against the frame period (nothing is read back or published)."""
    from ..scenes import SceneRunner, load_scene
    played = load_scene(scene).with_config(threads=threads, backend=backend)
    times = []
    with Simulation(played.config) as sim:
        sim.load_image(played.initial_image())
        runner = SceneRunner(played, sim)
        for i in range(round(seconds * fps)):
            start = time.perf_counter()
            runner.advance(1.0 / fps)
            if i >= fps:
                times.append(time.perf_counter() - start)
        steps = sim.steps
    ms = 1e3 * np.array(times)
    return {"scene": scene, "threads": threads, "frames": len(times), "steps": steps,
            "mean_ms": round(float(ms.mean()), 3), "median_ms": round(float(np.median(ms)), 3),
            "share_of_period": round(float(ms.mean()) * fps / 1e3, 4)}


def fixed_cost(steps: int = 2000, dense_steps: int = 20, repeats: int = 5, backend: str = "cpu",
               threads: int = 0) -> dict:
    """A step of a 32x32 canvas against a step of the dense 512² scene, timed in turns in this process;
    target (issue #20): at most 1 %. (Not the step's fixed part alone: without the rest rule the small
    canvas's sand piles and never settles, so most of its cells run every step, as blocked sand.)"""
    small = SimConfig(width=32, height=32, seed=1, backend=backend, threads=threads)
    big = SimConfig(width=512, height=512, seed=1, backend=backend, threads=threads)
    image, speed = dense_moving(32, 32, 240.0)
    big_image, big_speed = dense_moving(512, 512, 240.0)
    with Simulation(small) as a, Simulation(big) as b:
        a.load_image(image, speed)
        b.load_image(big_image, big_speed)
        a.step(10)
        b.step(3)
        pairs = [(1 / _median_rate(a, steps, 1), 1 / _median_rate(b, dense_steps, 1)) for _ in range(repeats)]
    small_s, big_s = (float(np.median(col)) for col in zip(*pairs))
    share = float(np.median([x / y for x, y in pairs]))
    return {"backend": backend, "small_us": round(1e6 * small_s, 2), "dense_512_us": round(1e6 * big_s, 1),
            "share": round(share, 4), "target": 0.01, "met": share <= 0.01}


#: the angle of repose's rule may cost at most this share of a dense 512² step (issue #29)
REPOSE_TARGET = 0.15


def repose_cost(side: int = 512, steps: int = 20, repeats: int = 7, angle: float = 30.0, backend: str = "cpu",
                threads: int = 0) -> dict:
    """What the angle of repose (SimConfig.repose_angle) adds to a step, against the same rules without
    it (sliding, the rest rule), timed in turns in this process, on two workloads: the dense scene
    (every grain moving, side²) and a block of sand collapsing into a heap (most of its grains
    blocked on a slope, where the rule looks sideways). ``extra_share``: each run stepped on from the
    same start, so the two canvases part as the rules make their sand move (heaps that keep flowing
    where the rule has them, or that stop at 45° without it); ``same_state_extra_share``: both stepped
    from the same states (each run's, taken after those pairs), what the rule's code costs alone."""
    dense_image, dense_speed = dense_moving(side, side, 240.0)
    block = np.zeros((side, side), bool)
    block[side // 4:, side * 3 // 8: side * 5 // 8] = True
    workloads = {"dense": (dense_image, dense_speed, 3),
                 "collapsing block": (sand(side, side, np.random.default_rng(1), block), None, side // 2)}
    out = {"backend": backend, "size": f"{side}x{side}", "angle_deg": angle, "target": REPOSE_TARGET}
    for name, (image, speed, warmup) in workloads.items():
        base = SimConfig(width=side, height=side, seed=1, backend=backend, sliding=True, resting=True,
                         threads=threads)
        with Simulation(base) as plain, Simulation(replace(base, repose_angle=angle)) as reposing:
            for sim in (plain, reposing):
                sim.load_image(image, speed)
                sim.step(warmup)
            pairs = [(1 / _median_rate(reposing, steps, 1), 1 / _median_rate(plain, steps, 1)) for _ in range(repeats)]
            same = _same_state_ratios(plain, reposing, steps, repeats)
        extra = float(np.median([x / y for x, y in pairs])) - 1.0
        out[name] = {"plain_ms": round(1e3 * float(np.median([y for _, y in pairs])), 3),
                     "repose_ms": round(1e3 * float(np.median([x for x, _ in pairs])), 3),
                     "extra_share": round(extra, 4), "same_state_extra_share": round(float(np.median(same)) - 1.0, 4)}
    out["met"] = out["dense"]["extra_share"] <= REPOSE_TARGET
    return out


def _same_state_ratios(plain: Simulation, reposing: Simulation, steps: int, repeats: int) -> list[float]:
    """The time ``reposing`` takes over ``plain`` to step ``steps`` steps from the same state, both
    runs' states (taken now) in turn, ``repeats`` times each. (An import wakes every cell: two steps
    untimed first.)"""
    states = [plain._backend.export_state(), reposing._backend.export_state()]
    ratios = []
    for _ in range(repeats):
        for state in states:
            times = []
            for sim in (reposing, plain):
                sim._backend.import_state(state)
                sim.step(2)
                times.append(1 / _median_rate(sim, steps, 1))
            ratios.append(times[0] / times[1])
    return ratios


def idle_vs_full(side: int, steps: int, repeats: int, backend: str = "gl") -> dict:
    """Per-step cost of an empty canvas, and of one 60 % full of sand settled
    under the rest rule, relative to the dense scene (tile skipping on)."""
    empty = np.zeros((side, side, 4), np.uint8)
    lower = np.broadcast_to(np.arange(side)[:, None] >= side * 0.4, (side, side))
    settled = sand(side, side, np.random.default_rng(1), lower)
    full, speed = dense_moving(side, side, 240.0)
    cfg = SimConfig(width=side, height=side, seed=1, backend=backend, sliding=True, resting=True)
    idle_rate = step_rate(cfg, empty, None, steps, repeats)
    settled_rate = step_rate(cfg, settled, None, steps, repeats, warmup=int(side * 0.6) + 20)
    full_rate = step_rate(SimConfig(width=side, height=side, seed=1, backend=backend), full, speed, steps, repeats)
    return {"size": f"{side}x{side}", "idle_ms": round(1e3 / idle_rate, 4),
            "settled_ms": round(1e3 / settled_rate, 4), "dense_ms": round(1e3 / full_rate, 3),
            "idle_over_dense": round(full_rate / idle_rate, 4),
            "settled_over_dense": round(full_rate / settled_rate, 4)}


def memory(limit_bytes: int = 2 * 2**30) -> list[dict]:
    """GL bytes per pixel of each precision and the largest square canvas in ``limit_bytes``."""
    from ..backends.gl import max_texture_size
    rows = []
    for precision in ("float", "rgba8"):
        with Simulation(SimConfig(width=256, height=256, precision=precision, backend="gl")) as sim:
            per_px = sim.memory_bytes() / (256 * 256)
        side = min(max_texture_size(), int((limit_bytes / per_px) ** 0.5))
        rows.append({"precision": precision, "bytes_per_pixel": round(per_px, 2),
                     "largest_square_in_2GiB": f"{side}x{side}"})
    return rows


def plot_scaling(rows: list[dict], path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    px = [r["pixels"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(px, [r["msteps"] for r in rows], "o-", label="GL step, dense scene (30 % moving sand)")
    ax.set_xscale("log")
    ax.set_xlabel("pixels")
    ax.set_ylabel("M cell-steps/s")
    ax.set_ylim(bottom=0)
    for r in rows:
        ax.annotate(r["size"], (r["pixels"], r["msteps"]), fontsize=8, xytext=(3, 3), textcoords="offset points")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Throughput against canvas size (llvmpipe, 2 cores)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

