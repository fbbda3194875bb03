"""Native twins' cost: the cart-pendulum's native FMUs against its pythonfmu FMUs, per closed-loop step.

The cart-pendulum description is designed into a temporary folder (fmus.design.design, the
native twins included, no check run). The closed loop (NSTSMC + plant, Gauss-Seidel, 1 ms,
regulation from (0.5 m, 0.3 rad)) runs two ways for each pair of FMUs:
- in a C loop: tests/hosts/cosim_host.c, built with cc, timing its own loop (COSIM_HOST_TIMING);
  the pythonfmu pair gets the environment docs/fmu-hosts.md asks for (PYTHONHOME, numpy);
- through the engine (orchestrate run's Simulator), wall time per step of ``run()``: the native
  pair on the Python loop and on the compiled loop (``--engine``), the pythonfmu pair on ``auto``.
  The orchestrate ratio is taken with the compiled loop, what ``auto`` picks for native FMUs.
Best of ``--repeats`` rounds, interleaved; one run prints every figure and ratio. The engine's
own share of a native step is (engine - C loop) / engine, for each loop: what the FMUs do not account for.

    python benchmarks/native_fmu_cost.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import fmpy
import numpy as np
from fmpy import extract, read_model_description

from fmus.design import design
from orchestrator.engine.simulator import Simulator
from orchestrator.system.loader import load_system

__all__ = ["main"]

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "controllers" / "design" / "examples" / "cart_pendulum.toml"
HOST = ROOT / "tests" / "hosts" / "cosim_host.c"
STATES = ("x", "v", "theta", "omega")
STEP = 1e-3


def _host(tmp: Path) -> Path:
    exe = tmp / "cosim_host"
    subprocess.run([shutil.which("cc") or "gcc", "-std=c99", "-O2", "-D_POSIX_C_SOURCE=200809L",
                    f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(exe), str(HOST), "-ldl"], check=True)
    return exe


def _c_loop(exe: Path, folder: Path, tmp: Path, steps: int, env: dict) -> float:
    """Seconds per closed-loop step in the C host."""
    args = [str(exe)]
    vrs = {}
    for role, name in (("controller", "CartPendulumNSTSMC"), ("plant", "CartPendulum")):
        fmu = folder / f"{name}.fmu"
        md = read_model_description(str(fmu))
        where = tmp / f"{folder.name}-{role}"
        if not where.exists():
            extract(str(fmu), unzipdir=str(where))
        args += [str(where), md.coSimulation.modelIdentifier, md.guid]
        vrs[role] = {v.name: v.valueReference for v in md.modelVariables}
    cv, pv = vrs["controller"], vrs["plant"]
    args += [repr(STEP), str(steps), ",".join(str(pv[n]) for n in STATES), ",".join(str(cv[n]) for n in STATES),
             str(cv["F"]), str(pv["F"]), f"{pv['x0']}=0.5", f"{pv['theta0']}=0.3"]
    done = subprocess.run(args, capture_output=True, text=True, env={**env, "COSIM_HOST_TIMING": "1"}, check=True)
    return float(done.stdout.strip())


def _engine(system: Path, steps: int, engine: str = "auto") -> float:
    """Seconds per closed-loop step of the engine's run() on ``engine`` (python, compiled, auto)."""
    loaded = load_system(str(system), {"stop_time": steps * STEP})
    with Simulator(loaded, ["plant.x", "plant.theta", "controller.F"], engine=engine) as simulator:
        simulator.run()  # warm: instantiated, first call paid
        start = time.perf_counter()
        simulator.run()
        return (time.perf_counter() - start) / steps


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    numpy_site = str(Path(np.__file__).resolve().parents[1])
    python_env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "PYTHONHOME": sys.base_prefix,
                  "PYTHONPATH": numpy_site}
    with tempfile.TemporaryDirectory(prefix="native-cost-") as name:
        tmp = Path(name)
        made = design(EXAMPLE, tmp / "cart")
        exe = _host(tmp)
        python_folder, native_folder = made.folder, made.folder / "native"
        loops = {"engine native, Python loop": "python", "engine native, compiled loop": "compiled"}
        rounds: dict[str, list[float]] = {k: [] for k in ("c native", "c python", *loops, "engine python")}
        for _ in range(args.repeats):
            rounds["c native"].append(_c_loop(exe, native_folder, tmp, 50_000, {}))
            rounds["c python"].append(_c_loop(exe, python_folder, tmp, 2_000, python_env))
            for key, engine in loops.items():
                rounds[key].append(_engine(native_folder / "cart_pendulum_nstsmc.toml", 20_000, engine))
            rounds["engine python"].append(_engine(python_folder / "cart_pendulum_nstsmc.toml", 2_000))
    best = {k: min(v) for k, v in rounds.items()}
    print(f"closed-loop step, cart-pendulum NSTSMC + plant (best of {args.repeats}, wall time):")
    for key, value in best.items():
        print(f"  {key:29s} {value * 1e6:9.2f} us/step")
    print(f"C loop:        native is {best['c python'] / best['c native']:.0f}x faster than pythonfmu")
    compiled = best["engine native, compiled loop"]
    print(f"orchestrate:   native (compiled loop) is {best['engine python'] / compiled:.1f}x faster than pythonfmu")
    for key in loops:
        own = best[key] - best["c native"]
        print(f"engine's own loop, {key.removeprefix('engine native, ')}: {own / best[key]:.0%} of a native step "
              f"through orchestrate ({own * 1e6:.2f} us of {best[key] * 1e6:.2f} us)")


if __name__ == "__main__":
    main()
