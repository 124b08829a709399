#include "master/emitters/mutation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/rng.h"

namespace qdfleet {

namespace {

void check_shapes(const Eigen::MatrixXf& x, const Eigen::VectorXf& lower, const Eigen::VectorXf& upper,
                  const char* what) {
  if (lower.size() != x.rows() || upper.size() != x.rows())
    throw std::invalid_argument(std::string(what) + ": bounds of the wrong size");
}

// One side of Deb's bounded SBX: the spread factor for a parent distance `span` and the
// distance `room` from the nearer parent to its bound.
double sbx_beta_q(double room, double span, double eta, double r) {
  const double beta = 1.0 + 2.0 * room / span;
  const double alpha = 2.0 - std::pow(beta, -(eta + 1.0));
  return r <= 1.0 / alpha ? std::pow(r * alpha, 1.0 / (eta + 1.0))
                          : std::pow(1.0 / (2.0 - r * alpha), 1.0 / (eta + 1.0));
}

}  // namespace

Eigen::MatrixXf gaussian_mutation(const Eigen::MatrixXf& parents, float sigma,
                                  const Eigen::VectorXf& lower, const Eigen::VectorXf& upper,
                                  Rng& rng) {
  check_shapes(parents, lower, upper, "gaussian_mutation");
  Eigen::MatrixXf noise(parents.rows(), parents.cols());
  rng.normals(noise.data(), static_cast<size_t>(noise.size()));
  Eigen::MatrixXf children = parents + sigma * noise;
  for (Eigen::Index j = 0; j < children.cols(); ++j)
    children.col(j) = children.col(j).cwiseMax(lower).cwiseMin(upper);
  return children;
}

void polynomial_mutation(Eigen::MatrixXf& x, double eta, double rate, double range_min,
                         double range_max, const Eigen::VectorXf& lower,
                         const Eigen::VectorXf& upper, Rng& rng) {
  check_shapes(x, lower, upper, "polynomial_mutation");
  const double width = range_max - range_min;
  const double power = 1.0 / (eta + 1.0);
  for (Eigen::Index j = 0; j < x.cols(); ++j)
    for (Eigen::Index k = 0; k < x.rows(); ++k) {
      if (rng.uniform() >= rate) continue;
      const double r = rng.uniform();
      const double delta = r < 0.5 ? std::pow(2.0 * r, power) - 1.0 : 1.0 - std::pow(2.0 * (1.0 - r), power);
      const float moved = static_cast<float>(x(k, j) + delta * width);
      x(k, j) = std::clamp(moved, lower[k], upper[k]);
    }
}

Eigen::MatrixXf sbx_crossover(const Eigen::MatrixXf& parents1, const Eigen::MatrixXf& parents2,
                              double eta, double rate, double range_min, double range_max,
                              const Eigen::VectorXf& lower, const Eigen::VectorXf& upper, Rng& rng) {
  if (parents2.rows() != parents1.rows() || parents2.cols() != parents1.cols())
    throw std::invalid_argument("sbx_crossover: parents of different shapes");
  check_shapes(parents1, lower, upper, "sbx_crossover");
  const Eigen::Index dim = parents1.rows(), n = parents1.cols();
  Eigen::MatrixXf children(dim, 2 * n);
  for (Eigen::Index j = 0; j < n; ++j) {
    auto a = children.col(2 * j);
    auto b = children.col(2 * j + 1);
    if (rng.uniform() >= rate) {
      const bool swap = rng.uniform() < 0.5;
      a = swap ? parents2.col(j) : parents1.col(j);
      b = swap ? parents1.col(j) : parents2.col(j);
      continue;
    }
    for (Eigen::Index k = 0; k < dim; ++k) {
      const double p1 = parents1(k, j), p2 = parents2(k, j);
      const double y1 = std::min(p1, p2), y2 = std::max(p1, p2);
      if (!(y2 - y1 > std::numeric_limits<float>::epsilon())) {
        a[k] = parents1(k, j);
        b[k] = parents2(k, j);
        continue;
      }
      const double r = rng.uniform();
      double c1 = 0.5 * ((y1 + y2) - sbx_beta_q(y1 - range_min, y2 - y1, eta, r) * (y2 - y1));
      double c2 = 0.5 * ((y1 + y2) + sbx_beta_q(range_max - y2, y2 - y1, eta, r) * (y2 - y1));
      c1 = std::clamp(c1, range_min, range_max);
      c2 = std::clamp(c2, range_min, range_max);
      const bool swap = rng.uniform() < 0.5;
      a[k] = std::clamp(static_cast<float>(swap ? c2 : c1), lower[k], upper[k]);
      b[k] = std::clamp(static_cast<float>(swap ? c1 : c2), lower[k], upper[k]);
    }
  }
  return children;
}

}  // namespace qdfleet
