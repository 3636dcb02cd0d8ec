"""
The code of a base commit beside the new code: a git worktree, and the environment that runs it.

``python scripts/bench.py --only graph [--base REV]`` runs the graph with both. The base is
checked out with ``git worktree add --detach`` into the bench's scratch folder and removed at
the end; its workspace packages (``ros2_ws/src/*``, the folders with a package.xml) go first on
PYTHONPATH, ahead of the venv's editable installs (setuptools' editable finder comes after
the path finder), and the launcher starts every node with ``python -m`` and the same
environment. A child process prints every package's ``__file__`` to prove which code runs.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import os
from pathlib import Path
import subprocess
import sys

from uuv_bringup.paths import CHECKOUT

DEFAULT_BASE = '8fdc81f'
"""Main's commit when issue 25's work began (the code the speed work is compared with)."""
PACKAGES = ('uuv_msgs_py', 'uuv_node_runtime', 'uuv_ft_controller', 'uuv_plant', 'uuv_bringup')
"""The workspace's Python packages, each in ``ros2_ws/src/<name>/<name>``."""


@dataclass
class Code:
    """One code under test: its label, commit, source root and the environment that runs it."""

    label: str
    commit: str
    root: Path
    env: dict
    worktree: bool = False  # created by the bench (removed by :func:`remove`)


def _git(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(['git', *args], cwd=cwd, capture_output=True, text=True)


def code_env(root: Path) -> dict:
    """Return the environment whose Python imports the workspace packages of checkout ``root``."""
    env = dict(os.environ)
    src = sorted(p.parent for p in (root.resolve() / 'ros2_ws' / 'src').glob('*/package.xml'))
    old = env.get('PYTHONPATH')
    env['PYTHONPATH'] = os.pathsep.join([*map(str, src), *([old] if old else [])])
    return env


def verify(code: Code) -> str | None:
    """Return None if a child with ``code.env`` imports every package from ``code.root``."""
    probe = ('import importlib, json; print(json.dumps({m: importlib.import_module(m).__file__ '
             f'for m in {PACKAGES!r}}}))')
    proc = subprocess.run([sys.executable, '-c', probe], env=code.env, capture_output=True,
                          text=True, cwd=code.root)
    if proc.returncode != 0:
        return f'{code.label} code does not import: {proc.stderr.strip().splitlines()[-1:]}'
    files = json.loads(proc.stdout)
    wrong = {m: f for m, f in files.items() if not Path(f).resolve().is_relative_to(code.root)}
    if wrong:
        return f'{code.label} code imports from elsewhere: {wrong}'
    return None


def new_code() -> Code:
    """Return the code this bench runs from (its checkout, else the installed packages)."""
    if CHECKOUT is None:
        return Code('new', 'installed', Path(sys.prefix), dict(os.environ))
    got = _git('rev-parse', '--short', 'HEAD', cwd=CHECKOUT)
    dirty = _git('status', '--porcelain', '--untracked-files=no', 'ros2_ws/src', cwd=CHECKOUT)
    commit = got.stdout.strip() or 'unknown'
    if dirty.stdout.strip():
        commit += '+edits'
    return Code('new', commit, CHECKOUT.resolve(), code_env(CHECKOUT))


def base_code(rev: str, work: Path) -> Code | str:
    """Check out ``rev`` as a worktree below ``work``; return it, or one line saying why not."""
    if CHECKOUT is None:
        return 'the base code cannot be checked out: this code is not run from a git checkout'
    got = _git('rev-parse', '--verify', '--quiet', f'{rev}^{{commit}}', cwd=CHECKOUT)
    if got.returncode != 0:
        shallow = _git('rev-parse', '--is-shallow-repository', cwd=CHECKOUT).stdout.strip()
        why = ' (a shallow clone: git fetch --unshallow)' if shallow == 'true' else ''
        return f'the base code cannot be checked out: commit {rev} is not in this clone{why}'
    sha = got.stdout.strip()
    where = (work / f'base_{sha[:10]}').resolve()
    add = _git('worktree', 'add', '--detach', str(where), sha, cwd=CHECKOUT)
    if add.returncode != 0:
        return f'the base code cannot be checked out: git worktree add: {add.stderr.strip()}'
    code = Code('base', sha[:7], where.resolve(), code_env(where), worktree=True)
    bad = verify(code)
    if bad:
        remove(code)
        return bad
    return code


def remove(code: Code) -> None:
    """Remove the worktree the bench created (nothing for the new code)."""
    if code.worktree and CHECKOUT is not None:
        _git('worktree', 'remove', '--force', str(code.root), cwd=CHECKOUT)
        _git('worktree', 'prune', cwd=CHECKOUT)
