"""
What a result depends on, beyond the code: the CPU, numpy's SIMD dispatch, the C library.

numpy picks its vectorised loops (and, on AVX-512 CPUs, vectorised transcendental functions
such as ``power``) by CPU feature at run time, so a batch-core result can differ in its last
bits between CPUs; the controller node's fused step uses the C library's scalar functions
(``math``). Results files record this (scripts/reproduce_paper.py, scripts/bench.py);
docs/results-paper.md, "Reproducibility across machines", says what was compared.
"""

from __future__ import annotations

import os
from pathlib import Path
import platform

__all__ = ['cpu_model', 'numpy_simd', 'describe', 'one_line']


def cpu_model() -> str:
    """Return the CPU's model name (/proc/cpuinfo), or platform.processor()."""
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def numpy_simd() -> dict:
    """Return numpy's SIMD baseline and the dispatch targets this CPU supports."""
    try:
        from numpy._core._multiarray_umath import (
            __cpu_baseline__ as baseline,
            __cpu_dispatch__ as dispatch,
            __cpu_features__ as features,
        )
    except ImportError:  # pragma: no cover (numpy < 2 or a changed private module)
        return {'baseline': [], 'dispatched': []}
    return {'baseline': list(baseline), 'dispatched': [t for t in dispatch if features.get(t)]}


def describe() -> dict:
    """Return the CPU, cores, Python, numpy and its SIMD dispatch, the C library."""
    import numpy as np

    libc, libc_version = platform.libc_ver()
    return {
        'cpu': cpu_model(),
        'cores': os.cpu_count(),
        'python': platform.python_version(),
        'numpy': np.__version__,
        'numpy_simd': numpy_simd(),
        'libc': f'{libc} {libc_version}'.strip() or 'unknown',
    }


def one_line(d: dict | None = None) -> str:
    """Return the machine on one line, for a results file."""
    d = describe() if d is None else d
    simd = d['numpy_simd']
    return (f'{d["cpu"]}, {d["cores"]} cores, Python {d["python"]}, numpy {d["numpy"]} '
            f'(SIMD baseline {"/".join(simd["baseline"]) or "-"}, dispatched '
            f'{"/".join(simd["dispatched"]) or "-"}), {d["libc"]}')
