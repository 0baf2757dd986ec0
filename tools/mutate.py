# SPDX-License-Identifier: GPL-3.0-or-later
"""Mutation testing: ``./sdf mutate [core|planted] [--only ID ...] [--limit N]``.

Two stages, each in a temporary copy of the checkout (which is never touched):

- core: mutmut over ``addon/core`` (the pure-Python layer), driven by the fast
  tests in ``tests/core`` that need no Blender, so thousands of mutants run in
  minutes.
- planted: the project's own list of GLSL and glue bugs (tools/planted.py),
  one at a time, each through the whole suite (``pytest -x``, the files most
  likely to catch it first).

Prints both kill rates. Not part of CI. ``./sdf mutate`` with no stage
and no filter keeps to ``--minutes`` (30 by default): planted bugs run two at
a time in an order that changes with the commit, for at most half of it, and
mutmut has the rest; whatever is not reached by then is counted and named as
such, so each run says how much it checked.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import hashlib
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = os.path.join(ROOT, ".venv", "bin", "python")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

MUTMUT_CFG = r"""[mutmut]
source_paths=addon/core
pytest_add_cli_args_test_selection=tests/core
also_copy=
    addon/__init__.py
    glsl
do_not_mutate_patterns=
    ^\s*(emit\(|\[)?f?"(\n)?\s*//[^"]*"\)?,?\s*$
"""
# (the last: lines that only emit a GLSL comment: changing the comment changes nothing)


def copy_tree(dest: str) -> None:
    """The checkout as it is (tracked and untracked, not ignored), with the
    launcher's venv linked in, so ./sdf in the copy needs no setup."""
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, check=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = os.path.join(ROOT, rel)
        if not os.path.isfile(src):
            continue
        os.makedirs(os.path.dirname(os.path.join(dest, rel)), exist_ok=True)
        shutil.copy2(src, os.path.join(dest, rel))
    os.symlink(os.path.join(ROOT, ".venv"), os.path.join(dest, ".venv"))


def run_core(args) -> tuple[int, int]:
    """mutmut over addon/core; returns (killed, total)."""
    with tempfile.TemporaryDirectory(prefix="sdf-mutmut-") as tmp:
        if args.keep:
            tmp = tempfile.mkdtemp(prefix="sdf-mutmut-kept-")
            print(f"sdf mutate core: keeping {tmp} (mutmut show NAME there)")
        copy_tree(tmp)
        with open(os.path.join(tmp, "setup.cfg"), "w", encoding="utf-8") as f:
            f.write(MUTMUT_CFG)
            if args.module:
                f.write("only_mutate=\n" + "".join(f"    addon/core/{m}.py\n" for m in args.module))
        t0 = time.perf_counter()
        env = dict(os.environ)
        env.pop("PYTHONDONTWRITEBYTECODE", None)  # pytest's rewritten test modules are cached across mutants
        env.pop("PYTHONPYCACHEPREFIX", None)  # ... beside them, in the copy
        try:
            run = subprocess.run([PY, "-m", "mutmut", "run", "--max-children", str(args.jobs)], cwd=tmp, env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                 timeout=args.core_seconds or None)
        except subprocess.TimeoutExpired as stopped:  # the budget: what was checked is in mutmut's results
            print(f"sdf mutate core: stopped at the time budget ({args.core_seconds:.0f} s)")
            run = subprocess.CompletedProcess(stopped.cmd, -1, (stopped.stdout or b"").decode(errors="replace")
                                              if isinstance(stopped.stdout, bytes) else (stopped.stdout or ""))
        res = subprocess.run([PY, "-m", "mutmut", "results", "--all", "true"], cwd=tmp, capture_output=True,
                             text=True, env=env)
        status: dict[str, str] = {}
        for line in res.stdout.splitlines():
            m = re.match(r"\s*([\w.]+__mutmut_\d+): (.+)", line)
            if m:
                status[m.group(1)] = m.group(2).strip()
        by_module: dict[str, dict[str, int]] = {}
        for name, st in status.items():
            counts = by_module.setdefault(".".join(name.split(".")[:3]), {})  # addon.core.<module>
            counts[st] = counts.get(st, 0) + 1
        killed = sum(1 for s in status.values() if s in ("killed", "timeout"))
        print(f"\nsdf mutate core: mutmut over addon/core with tests/core ({time.perf_counter() - t0:.0f} s)")
        for module, counts in sorted(by_module.items()):
            print(f"  {module:40s} " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
        survivors = sorted(n for n, s in status.items() if s not in ("killed", "timeout"))
        if args.list_survivors:
            for n in survivors:
                print("   ", n, status[n])
        total = len(status)
        unchecked = sum(1 for s in status.values() if s == "not checked")  # a run stopped before reaching them
        if total and unchecked == total:  # mutmut stopped before any mutant: say why (a failing test, mostly)
            print("sdf mutate core: mutmut checked no mutant; the end of its output:\n"
                  + "\n".join(run.stdout.splitlines()[-15:]))
        print(f"sdf mutate core: {killed} of {total} mutants killed ({100 * killed / max(total, 1):.1f} %)"
              + (f"; {unchecked} not reached, so {killed} of the {total - unchecked} checked "
                 f"({100 * killed / max(total - unchecked, 1):.1f} %)" if unchecked else ""))
        return killed, total


def _plant_and_test(m, snapshot: str) -> str:
    """One planted bug in its own copy of the snapshot, through the suite
    (``pytest -x``, its own test files first): the verdict line."""
    with tempfile.TemporaryDirectory(prefix="sdf-planted-") as parent:
        tmp = os.path.join(parent, "checkout")
        shutil.copytree(snapshot, tmp, symlinks=True)
        path = os.path.join(tmp, m.path)
        with open(path, encoding="utf-8") as f:
            text = f.read()
        if text.count(m.old) != 1:
            return f"STALE: the text to replace occurs {text.count(m.old)} times in {m.path}"
        with open(path, "w", encoding="utf-8") as f:
            f.write(text.replace(m.old, m.new))
        # every test file, named one by one so that pytest keeps this order
        first = [os.path.join("tests", t) for t in m.first]
        # not the planted list's own check: it fails on every planted copy (the entry's text
        # is gone from it), which counted a bug no test caught as killed
        every = sorted(os.path.relpath(os.path.join(d, f), tmp) for d, _, fs in os.walk(os.path.join(tmp, "tests"))
                       for f in fs if f.startswith("test_") and f.endswith(".py") and f != "test_planted_list.py")
        order = first + [f for f in every if f not in first]
        t0 = time.perf_counter()
        env = dict(os.environ)
        env.pop("PYTHONDONTWRITEBYTECODE", None)  # a temporary copy: caching rewritten tests saves seconds
        env.pop("PYTHONPYCACHEPREFIX", None)
        env["XDG_CACHE_HOME"] = os.path.join(tmp, ".cache")  # the copy's development repository goes with it
        env.setdefault("LP_NUM_THREADS", "1")  # one llvmpipe thread each: planted runs share the cores
        res = subprocess.run([PY, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-n", "0", *order],
                             cwd=tmp, capture_output=True, text=True, env=env, timeout=1800)
        failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", res.stdout, re.M)
        verdict = f"killed by {failed[0] if failed else 'a crash'}" if res.returncode != 0 else "SURVIVED"
        return f"{time.perf_counter() - t0:5.0f} s  {verdict}"


def planted_order(mutations: list, seed: str) -> list:
    """The planted bugs in an order of their own for each commit, so runs cut
    short by the budget cover different bugs first from one commit to the next."""
    order = list(mutations)
    random.Random(hashlib.sha256(seed.encode()).hexdigest()).shuffle(order)
    return order


def run_planted(args) -> tuple[int, int]:
    """The planted bugs through the suite, ``args.jobs`` at a time, starting
    none after ``args.planted_seconds`` (0: no limit); returns (killed,
    total), the bugs not reached counted in total."""
    from planted import MUTATIONS

    chosen = [m for m in MUTATIONS if not args.only or m.id in args.only][: args.limit or None]
    if args.planted_seconds:
        head = subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
        chosen = planted_order(chosen, head)
    t_all = time.perf_counter()
    deadline = t_all + args.planted_seconds if args.planted_seconds else None
    print(f"sdf mutate planted: {len(chosen)} planted bugs, {args.jobs} at a time, each through the suite (-x)"
          + (f", none started after {args.planted_seconds:.0f} s" if deadline else ""))
    snapshot = tempfile.mkdtemp(prefix="sdf-snapshot-")  # the checkout as it was when the run started
    copy_tree(snapshot)
    verdicts: dict[str, str] = {}

    def one(m):
        if deadline is not None and time.perf_counter() > deadline:
            return m, "not reached (time budget)"
        return m, _plant_and_test(m, snapshot)

    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for m, verdict in pool.map(one, chosen):
            verdicts[m.id] = verdict
            print(f"  {m.id:34s} {verdict}", flush=True)
    shutil.rmtree(snapshot, ignore_errors=True)
    killed = sum("killed" in v for v in verdicts.values())
    unreached = sum(v.startswith("not reached") for v in verdicts.values())
    total = len(chosen)
    print(f"sdf mutate planted: {killed} of {total} planted bugs killed ({100 * killed / max(total, 1):.1f} %) "
          f"in {time.perf_counter() - t_all:.0f} s"
          + (f"; {unreached} not reached, so {killed} of the {total - unreached} run "
             f"({100 * killed / max(total - unreached, 1):.1f} %)" if unreached else ""))
    return killed, total


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sdf mutate", description=__doc__.splitlines()[0])
    p.add_argument("stage", nargs="?", choices=("core", "planted", "all"), default="all")
    p.add_argument("--only", nargs="*", default=[], help="planted bugs to run, by id")
    p.add_argument("--limit", type=int, default=0, help="run at most this many planted bugs")
    p.add_argument("--module", nargs="*", default=[],
                   help="core modules to mutate, by name (mesher simplify ...; default: all of addon/core)")
    p.add_argument("--list-survivors", action="store_true", help="name every surviving core mutant")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 2,
                   help="mutmut worker processes, and planted bugs run at once")
    p.add_argument("--keep", action="store_true", help="keep mutmut's folder, to inspect survivors")
    p.add_argument("--minutes", type=float, default=None,
                   help="time budget (default 30 for ./sdf mutate with no stage or filter, else none; 0: none)")
    args = p.parse_args(argv)
    whole = args.stage == "all" and not (args.only or args.limit or args.module)
    minutes = args.minutes if args.minutes is not None else (30.0 if whole else 0.0)
    seconds = 60.0 * minutes
    args.planted_seconds = seconds / 2 if args.stage == "all" else seconds
    args.core_seconds = seconds / 2 if args.stage == "all" else seconds
    results = {}
    t0 = time.perf_counter()
    if args.stage in ("planted", "all"):
        results["planted (whole suite)"] = run_planted(args)
    if args.stage in ("core", "all"):
        if seconds and args.stage == "all":  # what the planted stage left of the budget
            args.core_seconds = max(60.0, seconds - (time.perf_counter() - t0))
        results["core (mutmut)"] = run_core(args)
    print()
    for name, (k, t) in results.items():
        print(f"kill rate, {name}: {k}/{t} = {100 * k / max(t, 1):.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
