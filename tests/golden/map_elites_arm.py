#!/usr/bin/env python3
"""MAP-Elites on the redundant arm, written from its definitions alone (no qdfleet code):

* the arm (Cully et al.; QDax's arm): angles are the cumulative sums of 2*pi*x - pi over the
  genes, the end effector (sum cos / 2n + 1/2, sum sin / 2n + 1/2), fitness -std(x);
* MAP-Elites (Lim et al. 2022, Sec. 3 and App. A): uniform random initial genotypes, then
  each generation a batch of parents drawn uniformly from the filled cells, Gaussian mutation
  x + sigma * N(0, 1) clipped to [0, 1], batch insertion (the best candidate of each cell,
  the lowest batch index on ties, replaces the elite only if strictly better);
* qdfleet's documented random numbers (common/rng.h): SplitMix64 streams keyed by
  derive_key(seed, 1 = variation, generation), uniform = 53 high bits, index = Lemire's
  multiply-shift, normals = Box-Muller on one 64-bit value per pair; grid cells with the
  first descriptor dimension fastest, a value on a boundary in the lower cell; newly filled
  cells join the selection list in ascending order after each batch.

Prints the final archive as `cell,fitness,descriptor_0,descriptor_1`, one row per filled
cell in cell order, for comparison with `qd-archive export`.

  map_elites_arm.py SEED DOF SHAPE0 SHAPE1 BATCH SIGMA GENERATIONS
"""
import math
import struct
import sys

MASK = (1 << 64) - 1
GAMMA = 0x9E3779B97F4A7C15


def f32(x):
    return struct.unpack("f", struct.pack("f", x))[0]


def mix64(z):
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def derive_key(parent, *tags):
    key = parent
    for tag in tags:
        key = mix64((mix64(key ^ 0x6A09E667F3BCC909) + tag * GAMMA) & MASK)
    return key


class Rng:
    def __init__(self, key):
        self.key, self.counter = key, 0

    def next_u64(self):
        self.counter += 1
        return mix64((self.key + self.counter * GAMMA) & MASK)

    def uniform(self):
        return (self.next_u64() >> 11) * 2.0 ** -53

    def index(self, n):
        return (self.next_u64() * n) >> 64

    def normals(self, n):
        out = []
        while len(out) < n:
            v = self.next_u64()
            u1 = ((v >> 40) + 1) * 2.0 ** -24
            u2 = (v & 0xFFFFFF) * 2.0 ** -24
            r = math.sqrt(-2.0 * math.log(u1))
            theta = 2.0 * math.pi * u2 - math.pi
            out += [f32(r * math.cos(theta)), f32(r * math.sin(theta))]
        return out[:n]


def arm(x):
    n = len(x)
    acc, cx, cy = 0.0, 0.0, 0.0
    for g in x:
        acc += 2.0 * math.pi * g - math.pi
        cx += math.cos(acc)
        cy += math.sin(acc)
    mean = sum(x) / n
    std = math.sqrt(max(0.0, sum((g - mean) ** 2 for g in x) / n))
    return -std, (cx / (2 * n) + 0.5, cy / (2 * n) + 0.5)


def cell_of(d, shape):
    index, stride = 0, 1
    for value, n in zip(d, shape):
        t = value * n
        if not t > 0:
            i = 0
        elif t >= n:
            i = n - 1
        else:
            i = int(t)
            if i > 0 and t == i:
                i -= 1
        index += i * stride
        stride *= n
    return index


def main():
    seed, dof, s0, s1, batch = (int(a) for a in sys.argv[1:6])
    sigma, generations = f32(float(sys.argv[6])), int(sys.argv[7])
    shape = (s0, s1)
    elites = {}  # cell -> (fitness, descriptor, genotype)
    selection = []  # filled cells in the order they join
    for generation in range(generations):
        rng = Rng(derive_key(seed, 1, generation))
        if not elites:
            children = [[f32(rng.uniform()) for _ in range(dof)] for _ in range(batch)]
        else:
            parents = [elites[selection[rng.index(len(selection))]][2] for _ in range(batch)]
            noise = rng.normals(dof * batch)  # column j holds genes j*dof .. j*dof + dof - 1
            children = [[min(1.0, max(0.0, f32(p + f32(sigma * noise[j * dof + k]))))
                         for k, p in enumerate(parent)] for j, parent in enumerate(parents)]
        best = {}
        for i, x in enumerate(children):
            fitness, d = arm(x)
            c = cell_of(d, shape)
            if c not in best or fitness > best[c][0]:
                best[c] = (fitness, d, x)
        new = []
        for c, candidate in best.items():
            if c not in elites:
                new.append(c)
                elites[c] = candidate
            elif candidate[0] > elites[c][0]:
                elites[c] = candidate
        selection += sorted(new)
    print("cell,fitness,descriptor_0,descriptor_1")
    for c in sorted(elites):
        fitness, d, _ = elites[c]
        print(f"{c},{fitness!r},{d[0]!r},{d[1]!r}")


if __name__ == "__main__":
    main()
