"""Python tasks of the SDK's tests (tests/python/test_sdk.py, tests/integration/python_fleet.sh)
and benchmark (tests/bench/python_sdk_bench.py). Configs name them as external tasks with
genotype_dim 6, genes in [-5, 5] and two descriptors in [0, 1]."""

import numpy as np


def sphere(genotypes):
    """Fitness -sum(x^2); descriptors: the first two genes scaled to [0, 1]."""
    x = genotypes.astype(np.float64)
    fitness = -np.sum(x * x, axis=1)
    descriptors = np.clip((x[:, :2] + 5.0) / 10.0, 0.0, 1.0)
    return fitness, descriptors, np.ones(len(x), dtype=bool)


def noisy_sphere(genotypes, seeds):
    """sphere plus noise drawn from each candidate's episode seed alone."""
    fitness, descriptors, valid = sphere(genotypes)
    noise = np.array([np.random.default_rng(int(s) & 0xFFFFFFFF).normal() for s in seeds])
    return fitness + 0.1 * noise, descriptors, valid


def walker(genotypes):
    """An episodic sphere: every candidate's episode runs 7 steps."""
    fitness, descriptors, valid = sphere(genotypes)
    return fitness, descriptors, valid, np.full(len(genotypes), 7, dtype=np.int32)


def refuses_some(genotypes):
    """Raises on a unit holding a candidate whose first gene exceeds 4.6 (a simulator that
    gives up): those units fail, are retried and quarantined."""
    if np.any(genotypes[:, 0] > 4.6):
        raise RuntimeError("the simulator refused a candidate beyond 4.6")
    return sphere(genotypes)


def half_invalid(genotypes):
    """sphere, with candidates whose first gene is negative invalid and NaN fitness for the
    last gene negative: both stay out of the archive."""
    fitness, descriptors, valid = sphere(genotypes)
    valid = genotypes[:, 0] >= 0
    fitness = np.where(genotypes[:, 5] < 0, np.nan, fitness)
    return fitness, descriptors, valid


def flat_descriptors(genotypes):
    fitness, descriptors, valid = sphere(genotypes)
    return fitness, descriptors[:, 0], valid


def string_valid(genotypes):
    fitness, descriptors, valid = sphere(genotypes)
    return fitness, descriptors, np.array(["yes"] * len(genotypes))


def two_values(genotypes):
    fitness, descriptors, _ = sphere(genotypes)
    return fitness, descriptors


def not_arrays(genotypes):
    return "fitness", None, True


def returns_too_many(genotypes):
    fitness, descriptors, valid = sphere(genotypes)
    return np.concatenate([fitness, fitness]), descriptors, valid
