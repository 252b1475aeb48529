#!/usr/bin/env python3
"""Run SPlisHSPlasH (PyPI `pysplishsplash`, float32 build) on calib's benchmark scene, headless.

Scene: closed box 0.60 (x) x 0.40 (y, up) x 0.22 (z) m; fluid block (0, 0, 0.005)-(0.21, 0.26, 0.215) m
in one corner, spacing 10 mm (particleRadius 0.005), density 2300, gravity 9.81 down y, 2.0 s simulated;
DFSPH + Weiler 2018 implicit viscosity; container as a RigidBodies wall (volume maps or Akinci particles).

Prints ONE JSON line to stdout; everything else (including SPlisHSPlasH's own log, which the C++ side
writes to stdout) goes to stderr.

Headless workarounds (see scripts/peer/README.md and /work/shared/peers.md):
  1. the system libGLdispatch.so.0 (Debian libglvnd0) is LD_PRELOADed: this script re-executes
     itself with LD_PRELOAD set (and with the venv's python) before importing the module;
  2. base.init() is called with the argv-list form;
  3. initSimulation() + runSimulation(), results are read, then os._exit().

Timing: runSimulation() first does the boundary preprocessing (volume-map build, or boundary-particle
sampling for Akinci; both cached under <out-dir>/Cache), then the time-step loop. A Python callback
fires at the end of every step, so t(last) - t(first) is the exact wall time of steps 2..N
(loop_wall_steps2toN_s). Step 1 is timed by SPlisHSPlasH's own "SimStep" timer, read in the first
callback (first_step_s). loop_wall_s = the sum of the two; if the timer cannot be read, the 2..N
figure is extrapolated to N steps instead (loop_wall_method says which). prep_s is the preprocessing
(start of runSimulation to start of step 1). simstep_sum_s (SPlisHSPlasH's timer over all steps,
without the Python callback) is reported as a cross-check.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.path.join(HERE, ".venv")
REEXEC_FLAG = "CALIB_SPLISH_BENCH_REEXEC"

# Benchmark scene geometry (metres).
BOX_MIN = (0.0, 0.0, 0.0)
BOX_MAX = (0.60, 0.40, 0.22)
FLUID_START = (0.0, 0.0, 0.005)
FLUID_END = (0.21, 0.26, 0.215)
PARTICLE_RADIUS = 0.005
DENSITY = 2300.0
GRAVITY = 9.81


def log(msg):
    print(f"[splishsplash_bench] {msg}", file=sys.stderr, flush=True)


def die(msg, code=1):
    log("ERROR: " + msg)
    sys.stderr.flush()
    os._exit(code)


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--nu", type=float, default=0.2,
                   help="kinematic viscosity [m2/s] (default 0.2 = 460 Pa s / 2300; 2.0 = 4600 Pa s; "
                        "water-like: 4.347826e-07 = 1e-3/2300)")
    p.add_argument("--nu-boundary", type=float, default=None,
                   help="Weiler 2018 viscosityBoundary [m2/s] (default: same as --nu)")
    p.add_argument("--boundary", type=int, choices=(0, 2), default=2,
                   help="boundaryHandlingMethod: 2 = Bender 2019 volume maps (default), 0 = Akinci 2012 particles")
    p.add_argument("--sampling-mode", type=int, choices=(0, 1), default=None,
                   help="Akinci wall sampling (boundary 0 only): 0 = Poisson disk (default; about 22,600 "
                        "wall particles, as in /work/shared/peers.md), 1 = regular triangle sampling "
                        "(17,066; the package default)")
    p.add_argument("--stop-at", type=float, default=2.0, help="simulated time [s] (default 2.0)")
    p.add_argument("--max-dt", type=float, default=0.005, help="cflMaxTimeStepSize [s] (default 0.005)")
    p.add_argument("--threads", type=int, default=None,
                   help="set OMP_NUM_THREADS (default: leave the environment as it is)")
    p.add_argument("--out-dir", default=os.path.join(HERE, "out"),
                   help="where the scene JSON, the boundary cache and SPlisHSPlasH's log go "
                        "(default scripts/peer/out, gitignored)")
    p.add_argument("--no-cache", action="store_true",
                   help="do not reuse/write SPlisHSPlasH's boundary cache (volume map rebuilt every run)")
    p.add_argument("--max-loop-wall", type=float, default=1800.0,
                   help="abort the loop (\"aborted\": true) after this many wall seconds (default 1800)")
    p.add_argument("--max-steps", type=int, default=200000,
                   help="abort the loop after this many steps (default 200000)")
    return p.parse_args(argv)


# --------------------------------------------------------------------------------------------
# Workaround 1: LD_PRELOAD the system libGLdispatch before the module is loaded (re-exec).
# --------------------------------------------------------------------------------------------
def find_gldispatch():
    env = os.environ.get("SPLISH_GLDISPATCH")
    if env:
        return env if os.path.exists(env) else None
    try:
        out = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True, timeout=20).stdout
        for line in out.splitlines():
            if "libGLdispatch.so.0 " in line and "x86-64" in line and "=>" in line:
                path = line.split("=>")[-1].strip()
                if os.path.exists(path):
                    return path
    except Exception:
        pass
    for cand in ("/lib/x86_64-linux-gnu/libGLdispatch.so.0", "/usr/lib/x86_64-linux-gnu/libGLdispatch.so.0",
                 "/usr/lib64/libGLdispatch.so.0", "/usr/lib/libGLdispatch.so.0"):
        if os.path.exists(cand):
            return cand
    return None


def ensure_environment(args):
    venv_py = os.path.join(VENV, "bin", "python")
    in_venv = os.path.realpath(sys.prefix) == os.path.realpath(VENV)
    gld = find_gldispatch()
    if gld is None:
        die("system libGLdispatch.so.0 not found; install the Debian package libglvnd0 "
            "(scripts/peer/setup.sh does this) or set SPLISH_GLDISPATCH=/path/to/libGLdispatch.so.0")
    preload = os.environ.get("LD_PRELOAD", "")
    has_preload = any(os.path.basename(p).startswith("libGLdispatch.so") for p in preload.replace(":", " ").split())
    want_threads = args.threads is not None and os.environ.get("OMP_NUM_THREADS") != str(args.threads)
    need_venv = not in_venv and os.path.exists(venv_py)

    if has_preload and not need_venv and not want_threads:
        return gld
    if os.environ.get(REEXEC_FLAG):
        # Already re-executed once; do not loop. Carry on with what we have.
        if not has_preload:
            die("LD_PRELOAD of libGLdispatch did not take effect after re-exec")
        return gld
    env = dict(os.environ)
    env[REEXEC_FLAG] = "1"
    if not has_preload:
        env["LD_PRELOAD"] = (gld + (" " + preload if preload else "")).strip()
    if args.threads is not None:
        env["OMP_NUM_THREADS"] = str(args.threads)
    py = venv_py if os.path.exists(venv_py) else sys.executable
    sys.stderr.flush()
    os.execve(py, [py, os.path.abspath(__file__)] + sys.argv[1:], env)
    return gld  # not reached


# --------------------------------------------------------------------------------------------
# Scene
# --------------------------------------------------------------------------------------------
def find_unitbox(sph_module):
    cands = [
        os.path.join(os.path.dirname(sys.executable), "data", "models", "UnitBox.obj"),
        os.path.join(sys.prefix, "bin", "data", "models", "UnitBox.obj"),
        os.path.join(VENV, "bin", "data", "models", "UnitBox.obj"),
        os.path.join(os.path.dirname(os.path.abspath(sph_module.__file__)), "..", "..", "..", "..", "bin",
                     "data", "models", "UnitBox.obj"),
    ]
    for c in cands:
        if os.path.exists(c):
            return os.path.realpath(c)
    die("UnitBox.obj not found in the pysplishsplash data (looked in: " + ", ".join(cands) + ")")


def scene_dict(args, unitbox):
    nu = args.nu
    nu_b = args.nu if args.nu_boundary is None else args.nu_boundary
    weiler = {"viscosity": nu, "viscosityBoundary": nu_b, "viscoMaxIter": 200, "viscoMaxError": 0.05}
    material = {"id": "Fluid", "density0": DENSITY, "viscosityMethod": 6}
    material.update(weiler)
    material["Weiler et al. 2018"] = dict(weiler)
    centre = [0.5 * (a + b) for a, b in zip(BOX_MIN, BOX_MAX)]
    size = [b - a for a, b in zip(BOX_MIN, BOX_MAX)]
    rigid = {
        "geometryFile": unitbox,
        "translation": centre,
        "rotationAxis": [1, 0, 0],
        "rotationAngle": 0,
        "scale": size,
        "color": [0.1, 0.4, 0.6, 1.0],
        "isDynamic": False,
        "isWall": True,
        "mapInvert": True,
        "mapThickness": 0.0,
        "mapResolution": [60, 40, 22],
    }
    if args.boundary == 0:
        rigid["samplingMode"] = 0 if args.sampling_mode is None else args.sampling_mode
    return {
        "Configuration": {
            "stopAt": args.stop_at,
            "particleRadius": PARTICLE_RADIUS,
            "simulationMethod": 4,
            "gravitation": [0.0, -GRAVITY, 0.0],
            "timeStepSize": 0.001,
            "cflMethod": 1,
            "cflFactor": 1,
            "cflMaxTimeStepSize": args.max_dt,
            "boundaryHandlingMethod": args.boundary,
            "DFSPH": {
                "minIterations": 2,
                "maxIterations": 100,
                "maxError": 0.05,
                "maxIterationsV": 100,
                "maxErrorV": 0.1,
                "enableDivergenceSolver": True,
            },
        },
        "Materials": [material],
        "RigidBodies": [rigid],
        "FluidBlocks": [{
            "denseMode": 0,
            "start": list(FLUID_START),
            "end": list(FLUID_END),
            "translation": [0.0, 0.0, 0.0],
            "scale": [1, 1, 1],
        }],
    }


def cpu_snapshot():
    """(host busy CPU s, host steal s, this process's CPU s) for spotting other load on the machine."""
    try:
        hz = os.sysconf("SC_CLK_TCK")
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
        v += [0] * (8 - len(v))
        busy = (v[0] + v[1] + v[2] + v[5] + v[6]) / hz  # user nice system irq softirq
        steal = v[7] / hz
    except Exception:
        busy = steal = None
    t = os.times()
    return busy, steal, t.user + t.system


def read_positions(fm, n):
    """(n, 3) float array of fluid positions, or None."""
    import numpy as np
    try:
        buf = fm.getFieldBuffer("position")
        arr = np.array(buf, copy=True)
        if arr.size >= 3 * n:
            return arr.reshape(-1, 3)[:n].astype(np.float64)
    except Exception as e:  # fall back to per-particle access
        log(f"getFieldBuffer('position') unavailable ({e!r}); reading particles one by one")
    try:
        return np.array([np.asarray(fm.getPosition(i)).reshape(3) for i in range(n)], dtype=np.float64)
    except Exception as e:
        log(f"could not read particle positions: {e!r}")
        return None


def main():
    args = parse_args(sys.argv[1:])
    gld = ensure_environment(args)

    # SPlisHSPlasH's logger writes to the process's stdout: keep the real stdout for the JSON line
    # and point fd 1 at stderr for everything else.
    sys.stdout.flush()
    json_fd = os.dup(1)
    os.dup2(2, 1)

    try:
        import importlib.metadata as md
        import pysplishsplash as sph
    except Exception as e:
        die(f"cannot import pysplishsplash ({e!r}); run scripts/peer/setup.sh first")
    try:
        version = md.version("pysplishsplash")
    except Exception:
        version = "unknown"

    threads_env = os.environ.get("OMP_NUM_THREADS")
    threads = int(threads_env) if threads_env and threads_env.isdigit() else os.cpu_count()

    out_dir = os.path.abspath(args.out_dir)
    os.makedirs(out_dir, exist_ok=True)
    tag = f"b{args.boundary}_nu{args.nu:g}_dt{args.max_dt:g}"
    scene_file = os.path.join(out_dir, f"scene_{tag}.json")
    run_dir = os.path.join(out_dir, f"run_{tag}")
    os.makedirs(run_dir, exist_ok=True)
    unitbox = find_unitbox(sph)
    with open(scene_file, "w") as f:
        json.dump(scene_dict(args, unitbox), f, indent=2)
    log(f"pysplishsplash {version}, LD_PRELOAD={os.environ.get('LD_PRELOAD')}, OMP_NUM_THREADS={threads_env}")
    log(f"scene: {scene_file}")

    base = sph.Exec.SimulatorBase()
    # Workaround 2: the argv-list form of init (init(sceneFile=..., useGui=False) crashes).
    argv = ["SPlisHSPlasH", "--no-gui", "--no-initial-pause", "--stopAt", repr(float(args.stop_at)),
            "--output-dir", run_dir]
    if args.no_cache:
        argv.append("--no-cache")
    argv.append(scene_file)
    base.init(argv, "calib peer bench")

    tm = sph.TimeManager.getCurrent()
    stamps = []     # perf_counter at the end of each step
    dts = []        # step size used by each step
    state = {"aborted": False, "t_run": None, "last_time": 0.0}

    def simstep_timer():
        """(total seconds, count) of SPlisHSPlasH's own "SimStep" timer, or (None, None)."""
        try:
            for v in sph.Utilities.Timing.m_averageTimes.values():
                if v.name == "SimStep":
                    return v.totalTime / 1000.0, int(v.counter)  # totalTime is in ms
        except Exception as e:
            if not state.get("timer_warned"):
                state["timer_warned"] = True
                log(f"SimStep timer not readable: {e!r}")
        return None, None

    def on_step():
        now = time.perf_counter()
        t = tm.getTime()
        dts.append(t - state["last_time"])
        state["last_time"] = t
        stamps.append(now)
        if len(stamps) == 1:
            state["cpu0"] = cpu_snapshot()
            tot, cnt = simstep_timer()
            if cnt == 1:
                state["first_step_s"] = tot
        if not state["aborted"] and (len(stamps) >= args.max_steps or now - stamps[0] > args.max_loop_wall):
            state["aborted"] = True
            log(f"aborting: {len(stamps)} steps, {now - stamps[0]:.1f} s of loop wall time at t = {t:.4f} s")
            base.setValueFloat(base.STOP_AT, max(t * 0.5, 1e-9))  # stopAt < time ends the loop

    base.setTimeStepCB(on_step)

    # Workaround 3: initSimulation + runSimulation (base.run() cleans up before results can be read).
    t0 = time.perf_counter()
    base.initSimulation()
    t1 = time.perf_counter()
    sim = sph.Simulation.getCurrent()
    fm = sim.getFluidModel(0)
    n_fluid = int(fm.numActiveParticles())
    log(f"initSimulation: {t1 - t0:.2f} s, {n_fluid} fluid particles; running (boundary preprocessing first)")
    state["last_time"] = tm.getTime()
    state["t_run"] = time.perf_counter()
    base.runSimulation()
    t_end = time.perf_counter()
    cpu1 = cpu_snapshot()

    steps = len(stamps)
    if steps < 2:
        die(f"simulation ran only {steps} step(s)")
    loop_2n = stamps[-1] - stamps[0]
    first = state.get("first_step_s")
    if first is not None:
        # steps 2..N from the callback clock, step 1 from SPlisHSPlasH's SimStep timer
        loop_wall = loop_2n + first
        loop_method = "callback_2toN_plus_simstep_1"
    else:
        loop_wall = loop_2n * steps / (steps - 1)
        loop_method = "callback_2toN_extrapolated"
    sim_time = float(tm.getTime())
    mean_dt = sim_time / steps

    result = {
        "code": "SPlisHSPlasH",
        "version": version,
        "precision": "float32",
        "boundary": "volume_maps" if args.boundary == 2 else "akinci_particles",
        "boundaryHandlingMethod": args.boundary,
        "viscosity_m2_s": args.nu,
        "particles": n_fluid,
        "steps": steps,
        "mean_dt_s": float(f"{mean_dt:.6g}"),
        "min_dt_s": float(f"{min(dts):.6g}"),
        "max_dt_s": float(f"{max(dts):.6g}"),
        "sim_time_s": float(f"{sim_time:.6g}"),
        "loop_wall_s": round(loop_wall, 3),
        "wall_s_per_sim_s": round(loop_wall / sim_time, 3) if sim_time > 0 else None,
        "threads": threads,
        "loop_wall_method": loop_method,
        "loop_wall_steps2toN_s": round(loop_2n, 3),
        "first_step_s": None if first is None else round(first, 4),
        "prep_s": round(stamps[0] - state["t_run"] - (first or 0.0), 3),
        "init_s": round(t1 - t0, 3),
        "total_wall_s": round(t_end - t0, 3),
        "aborted": state["aborted"],
    }

    # Other load on the machine during steps 2..N: a busy machine makes the timing meaningless.
    cpu0 = state.get("cpu0")
    if cpu0 is not None and cpu0[0] is not None and cpu1[0] is not None:
        own = cpu1[2] - cpu0[2]
        result["own_cpu_s"] = round(own, 2)
        result["other_cpu_s"] = round(max(0.0, (cpu1[0] - cpu0[0]) - own), 2)
        result["steal_s"] = round(cpu1[1] - cpu0[1], 2)
        result["quiet"] = not (result["other_cpu_s"] > 0.05 * loop_2n * max(1, threads)
                               or result["steal_s"] > 0.05 * loop_2n)
        if not result["quiet"]:
            log(f"WARNING: the machine was not quiet during the loop: other processes used "
                f"{result['other_cpu_s']} CPU s and steal was {result['steal_s']} s over {loop_2n:.1f} s "
                f"of loop; this timing is not a clean one")

    # SPlisHSPlasH's own timer for TimeStep::step() (excludes the Python callback), as a cross-check.
    ss_sum, ss_count = simstep_timer()
    if ss_sum is not None:
        result["simstep_sum_s"] = round(ss_sum, 3)
        result["simstep_count"] = ss_count

    if args.boundary == 0:
        try:
            nb = 0
            for i in range(sim.numberOfBoundaryModels()):
                nb += int(sim.getBoundaryModel(i).numberOfParticles())
            result["boundary_particles"] = nb
        except Exception as e:
            log(f"boundary particle count not readable: {e!r}")

    pos = read_positions(fm, n_fluid)
    if pos is not None and len(pos) == n_fluid:
        import numpy as np
        finite = np.isfinite(pos).all(axis=1)
        if finite.all():
            result["front_x_m"] = round(float(pos[:, 0].max()), 4)
            result["max_y_m"] = round(float(pos[:, 1].max()), 4)
            tol = 2 * PARTICLE_RADIUS
            lo = np.array(BOX_MIN) - tol
            hi = np.array(BOX_MAX) + tol
            result["escaped"] = int((~((pos >= lo) & (pos <= hi)).all(axis=1)).sum())
        else:
            result["front_x_m"] = None
            result["nonfinite"] = int((~finite).sum())

    log(f"done: {steps} steps, loop {loop_wall:.2f} s, total {t_end - t0:.2f} s; log in {run_dir}/log")
    os.write(json_fd, (json.dumps(result) + "\n").encode())
    sys.stderr.flush()
    os._exit(3 if state["aborted"] else 0)  # workaround 3: skip SPlisHSPlasH's teardown


if __name__ == "__main__":
    main()
