// Mutation and crossover operators of MAP-Elites besides Iso+LineDD (isoline.h): Gaussian
// mutation, polynomial mutation and simulated binary crossover (Deb 2001), the last two as
// Sferes2 implements them. Every draw comes from the Rng given, in a documented order, so
// the children are a function of the Rng's position alone. Children are clipped to
// [lower, upper].
#pragma once

#include <Eigen/Core>

namespace qdfleet {

class Rng;

// child = parent + sigma * N(0, I), column by column (parents: genotype_dim x n).
Eigen::MatrixXf gaussian_mutation(const Eigen::MatrixXf& parents, float sigma,
                                  const Eigen::VectorXf& lower, const Eigen::VectorXf& upper,
                                  Rng& rng);

// Polynomial mutation in place: each gene, in order, draws u; when u < rate it draws r and
// moves by delta * (range_max - range_min), delta = (2r)^(1/(eta+1)) - 1 for r < 0.5 and
// 1 - (2(1 - r))^(1/(eta+1)) otherwise.
void polynomial_mutation(Eigen::MatrixXf& x, double eta, double rate, double range_min,
                         double range_max, const Eigen::VectorXf& lower,
                         const Eigen::VectorXf& upper, Rng& rng);

// Simulated binary crossover of parents1.col(j) and parents2.col(j), into children
// 2j and 2j + 1 (genotype_dim x 2n). Per pair: u < rate crosses (else the children are
// copies of the two parents, in an order drawn by a coin); a crossed gene whose parents
// differ draws r and a coin (Deb's bounded SBX on [range_min, range_max]), the others
// are copied from the parent of the same side.
Eigen::MatrixXf sbx_crossover(const Eigen::MatrixXf& parents1, const Eigen::MatrixXf& parents2,
                              double eta, double rate, double range_min, double range_max,
                              const Eigen::VectorXf& lower, const Eigen::VectorXf& upper, Rng& rng);

}  // namespace qdfleet
