"""`orchestrate design` for every shipped example, against a baseline commit, in one run.

Each example of controllers/design/examples/ is designed by this tree's `orchestrate design`
(derivation, code generation, the four FMUs, the check run) and by the baseline's, a copy of
commit ``--base`` (default f639c4c, before issue 24) exported with `git archive` into a
temporary folder; both run as subprocesses with their own tree first on PYTHONPATH, one after
the other per example (the order alternating), with the same description file. Printed: the
wall-clock and CPU seconds (the child's user + system time, which the other jobs on a shared
machine disturb less) of both, their ratio, and the slowest derivation step of this tree's run
(from its progress lines). A baseline run longer than ``--timeout`` is stopped and shown as
``> T``: the pendubot and the acrobot did not finish in 10 minutes before issue 24.

    python benchmarks/design.py [--quick] [--base REV] [--timeout S]

``--quick`` designs the cart-pendulum only.
"""

from __future__ import annotations

import argparse
import io
import os
import re
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from common import print_table, ratio

__all__ = ["main"]

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "controllers" / "design" / "examples"
STEP = re.compile(r"^design: (?P<what>.*?)(?: \(\d+\))? \.\.\. (?P<seconds>\d+\.\d+) s$", re.MULTILINE)
RUN = "import sys; from orchestrator.cli import main; sys.exit(main())"
GOAL, CART_GOAL = 60.0, 10.0  # [s] wall clock per example, and for the cart-pendulum (issue 24)


def _export(rev: str, into: Path) -> None:
    """The tree of commit ``rev`` into ``into`` (no worktree: nothing is registered in the repository)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")


def _design(tree: Path, example: Path, out: Path, timeout: float) -> tuple[float, float, str, bool]:
    """(wall seconds, CPU seconds, stderr, finished) of one `orchestrate design` of ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, "-c", RUN, "design", str(example), "--out", str(out)], cwd=out.parent,
                              env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return timeout, float("nan"), "", False
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{tree}: orchestrate design {example.name} exited {done.returncode}:\n{done.stderr}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), done.stderr, True


def main(argv: Sequence[str] | None = None) -> None:
    """Design every example with both trees and print the table, the slowest steps and the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the cart-pendulum only")
    parser.add_argument("--base", default="f639c4c", help="the baseline commit (default f639c4c)")
    parser.add_argument("--timeout", type=float, default=120.0, help="[s] a baseline run longer is stopped (default 120)")
    args = parser.parse_args(argv)
    examples = [EXAMPLES / "cart_pendulum.toml"] if args.quick else sorted(EXAMPLES.glob("*.toml"))
    rows, ratios, slowest = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        _export(args.base, base)
        for k, example in enumerate(examples):
            runs = {}
            order = ("base", "new") if k % 2 == 0 else ("new", "base")
            for which in order:
                tree = base if which == "base" else ROOT
                runs[which] = _design(tree, example, Path(tmp) / f"{which}_{example.stem}",
                                      args.timeout if which == "base" else 3600.0)
            (bw, bc, _, finished), (nw, nc, err, _) = runs["base"], runs["new"]
            steps = [(m["what"], float(m["seconds"])) for m in STEP.finditer(err)]
            what, seconds = max(steps, key=lambda s: s[1])
            goal = CART_GOAL if example.stem == "cart_pendulum" else GOAL
            rows.append((example.stem, f"{bw:.1f}" if finished else f"> {args.timeout:g}", f"{nw:.1f}",
                         f"{bc:.1f}" if finished else "-", f"{nc:.1f}", "yes" if nw < goal else "NO"))
            slowest.append((example.stem, what, seconds))
            if finished:
                ratios.append((example.stem, ratio(nw, bw), ratio(nc, bc)))
    print_table("orchestrate design per example [s]: baseline and this tree, wall clock and CPU of the child",
                ["example", "base wall", "new wall", "base CPU", "new CPU", f"< goal ({CART_GOAL:g} s cart, {GOAL:g} s)"], rows)
    print_table("Slowest step of this tree's run (its progress lines)", ["example", "step", "seconds"], slowest)
    print()
    for name, wall, cpu in ratios:
        print(f"ratio new / base, {name}: wall {wall}, CPU {cpu}")


if __name__ == "__main__":
    main()
