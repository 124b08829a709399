"""A Python task for qdfleet: Rastrigin, with the means of the genotype's two halves as the
descriptor. evaluate() gets a whole work unit at once (float32, one row a candidate).

  embedded:  PYTHONPATH=build/python /usr/bin/python3 deploy/examples/python/rastrigin.py [OUT_DIR]
  a fleet:   build/qd-master deploy/examples/python/rastrigin.pbtxt --lcm-url URL
             PYTHONPATH=build/python /usr/bin/python3 -m qdfleet serve \
                 deploy/examples/python/rastrigin.py:evaluate --task py_rastrigin --lcm-url URL --threads 2
"""

import os
import sys

import numpy as np

import qdfleet


def evaluate(genotypes):
    x = genotypes.astype(np.float64)
    fitness = -(10.0 * x.shape[1] + np.sum(x * x - 10.0 * np.cos(2.0 * np.pi * x), axis=1))
    half = x.shape[1] // 2
    descriptors = np.stack([x[:, :half].mean(axis=1), x[:, half:].mean(axis=1)], axis=1)
    return fitness, descriptors, np.ones(len(x), dtype=bool)


if __name__ == "__main__":
    config = os.path.join(os.path.dirname(os.path.abspath(__file__)), "rastrigin.pbtxt")
    out = sys.argv[1] if len(sys.argv) > 1 else None  # None: out/py_rastrigin
    archive = qdfleet.run(config, evaluate, workers=2, out=out)
    best = np.argmax(archive["fitness"])
    print(f"{archive['filled']} elites, QD score {archive['qd_score']:.1f}, best fitness "
          f"{archive['fitness'][best]:.3f} in cell {archive['cell'][best]}; output in {archive['out_dir']}")
