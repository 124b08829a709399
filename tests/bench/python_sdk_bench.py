"""qd-bench-python: evaluations per second of a trivial task written in Python, run through
the SDK (qdfleet.run), against the same task built into qdfleet (sphere_qdax) and against a
numpy ask/tell MAP-Elites loop calling the same Python function (the loop pyribs users
write; the same algorithm: grid archive, iso-line variation, one batch per generation).

  PYTHONPATH=build/python:tests/python /usr/bin/python3 tests/bench/python_sdk_bench.py [EVALUATIONS]

First the evaluator alone, per work unit of 1 to 1000 candidates: the built-in task's C++
evaluator, the Python function called directly, and the same function behind the SDK's
evaluator (what a worker thread calls: GIL, arrays in and out, checks); the difference of the
last two is the SDK's overhead. Then whole runs (median of 3) with one evaluation thread
(qd-run --workers 1) beside the master's, and the ask/tell loop on one core.
"""

import os
import sys
import tempfile
import time

import numpy as np

import qdfleet
from qdfleet import _qdfleet

GENES = 10
CELLS = (50, 50)
BATCH = 1000


def sphere_qdax(genotypes):
    """QDax's sphere, as the built-in sphere_qdax: genes p in [0, 1] read as x = 10 p - 5."""
    x = 10.0 * genotypes.astype(np.float64) - 5.0
    return -np.sum(x * x, axis=1), genotypes[:, :2].astype(np.float64), np.ones(len(x), dtype=bool)


def config(task, evaluations, unit_size):
    return f"""
name: "bench_python"
seed: 1
task {{ {task} }}
archive {{ grid {{ shape: [{CELLS[0]}, {CELLS[1]}] }} }}
emitter {{ map_elites {{ batch_size: {BATCH} }} }}
budget {{ max_evaluations: {evaluations} }}
scheduler {{ unit_size: {unit_size} }}
output {{ checkpoint_every: 1000000 }}
"""


BUILT_IN = f'name: "sphere_qdax" function {{ dimensions: {GENES} }}'
EXTERNAL = (f'name: "py_sphere_qdax" qd_offset: {25 * GENES} external {{ genotype_dim: {GENES} genotype_lower: 0 '
            'genotype_upper: 1 descriptor_lower: [0, 0] descriptor_upper: [1, 1] }')


def timed_run(task, evaluate, evaluations, unit_size, scratch):
    """The median wall time of 3 runs, and the last run's archive."""
    times = []
    for _ in range(3):
        out = os.path.join(scratch, f"{len(os.listdir(scratch))}")
        start = time.perf_counter()
        result = qdfleet.run(config(task, evaluations, unit_size), evaluate, workers=1, out=out, quiet=True,
                             no_plot=True)
        times.append(time.perf_counter() - start)
        assert result["evaluations"] == evaluations, result["evaluations"]
    return sorted(times)[1], result


def per_call(function, calls):
    """Seconds a call: the best of 5 rounds of `calls` calls."""
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        function(calls)
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def evaluator_costs(scratch):
    """Per unit: the built-in evaluator, the function called directly, the function through
    the SDK's evaluator (microseconds)."""
    built_in, external = os.path.join(scratch, "built_in.pbtxt"), os.path.join(scratch, "external.pbtxt")
    for path, task in ((built_in, BUILT_IN), (external, EXTERNAL)):
        with open(path, "w") as f:
            f.write(config(task, 1000, 100))
    key = _qdfleet.config_task_key(external, [])
    _qdfleet.register_function(key, sphere_qdax, False)
    try:
        print(f"{'candidates a unit':>18s} {'C++ built-in':>13s} {'Python direct':>14s} {'Python via SDK':>15s} "
              f"{'SDK overhead':>13s}")
        for count in (1, 10, 100, 1000):
            calls = max(20, 20000 // count)
            x = np.zeros((count, GENES), dtype=np.float32)

            def direct(n):
                for _ in range(n):
                    sphere_qdax(x)

            cpp = per_call(lambda n: _qdfleet.time_evaluator(built_in, count, n), calls)
            py = per_call(direct, calls)
            sdk = per_call(lambda n: _qdfleet.time_evaluator(external, count, n), calls)
            print(f"{count:18d} {1e6 * cpp:11.2f}us {1e6 * py:12.2f}us {1e6 * sdk:13.2f}us {1e6 * (sdk - py):11.2f}us")
    finally:
        _qdfleet.unregister_function(key)


def ask_tell(evaluations, rng):
    """MAP-Elites as an ask/tell loop in numpy (what a pyribs GridArchive with an iso-line
    emitter does per generation), evaluating each batch with the Python function."""
    cells = CELLS[0] * CELLS[1]
    fitness = np.full(cells, -np.inf)
    genotypes = np.zeros((cells, GENES), dtype=np.float32)
    done = 0
    start = time.perf_counter()
    while done < evaluations:
        filled = np.flatnonzero(np.isfinite(fitness))
        if len(filled) == 0:  # ask: the first batch is uniform in the box
            batch = rng.random((BATCH, GENES), dtype=np.float32)
        else:  # ask: iso-line children of random elites
            a = genotypes[rng.choice(filled, BATCH)]
            b = genotypes[rng.choice(filled, BATCH)]
            batch = a + 0.005 * rng.standard_normal((BATCH, GENES)) + 0.05 * rng.standard_normal((BATCH, 1)) * (b - a)
            batch = np.clip(batch, 0, 1).astype(np.float32)
        f, d, valid = sphere_qdax(batch)
        # tell: each child takes its cell when it beats the cell's elite
        index = np.minimum((d * CELLS).astype(int), np.array(CELLS) - 1)
        cell = index[:, 0] * CELLS[1] + index[:, 1]
        order = np.lexsort((-f, cell))  # by cell, best first
        first = np.ones(len(order), dtype=bool)
        first[1:] = cell[order][1:] != cell[order][:-1]
        best = order[first & valid[order]]
        better = f[best] > fitness[cell[best]]
        fitness[cell[best[better]]] = f[best[better]]
        genotypes[cell[best[better]]] = batch[best[better]]
        done += BATCH
    return time.perf_counter() - start, int(np.isfinite(fitness).sum())


def main():
    evaluations = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
    with tempfile.TemporaryDirectory(prefix="qdfleet-bench-") as scratch:
        print(f"the evaluator of a {GENES}-gene sphere, per work unit")
        evaluator_costs(scratch)
        print(f"\nwhole runs: {evaluations} evaluations, grid {CELLS[0]}x{CELLS[1]}, batch {BATCH}")
        print(f"{'run':44s} {'eval/s':>10s} {'filled':>7s}")
        for unit_size in (100, 1000):
            for name, task, evaluate in (("built-in sphere_qdax", BUILT_IN, None),
                                         ("Python function via qdfleet.run", EXTERNAL, sphere_qdax)):
                seconds, result = timed_run(task, evaluate, evaluations, unit_size, scratch)
                print(f"{name + ', unit ' + str(unit_size):44s} {evaluations / seconds:10.0f} {result['filled']:7d}")
        loop_s, filled = ask_tell(evaluations, np.random.default_rng(1))
        print(f"{'numpy ask/tell loop, batch ' + str(BATCH):44s} {evaluations / loop_s:10.0f} {filled:7d}")


if __name__ == "__main__":
    main()
