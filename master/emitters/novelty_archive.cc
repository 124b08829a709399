#include "master/emitters/novelty_archive.h"

#include <algorithm>
#include <cmath>
#include <nanoflann.hpp>
#include <stdexcept>
#include <vector>

#include "common/config_error.h"
#include "proto/emitters/es_state.pb.h"

namespace qdfleet {

struct NoveltyArchive::Index {
  // nanoflann's dataset interface over the first `size` columns.
  struct Dataset {
    const Eigen::MatrixXd* points;
    size_t size;
    size_t kdtree_get_point_count() const { return size; }
    double kdtree_get_pt(size_t i, size_t d) const { return (*points)(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(i)); }
    template <class Box>
    bool kdtree_get_bbox(Box&) const { return false; }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Dataset>,
                                                   Dataset, -1, size_t>;
  Dataset data;
  Tree tree;
  Index(const Eigen::MatrixXd* points, size_t size, int dim)
      : data{points, size}, tree(dim, data, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    tree.buildIndex();
  }
};

NoveltyArchive::NoveltyArchive(int capacity, int dim, bool growable) : growable_(growable) {
  if (capacity < 1 || dim < 1) throw std::invalid_argument("novelty archive needs capacity, dim >= 1");
  points_ = Eigen::MatrixXd::Zero(dim, capacity);
}

NoveltyArchive::~NoveltyArchive() = default;
NoveltyArchive::NoveltyArchive(NoveltyArchive&&) noexcept = default;
NoveltyArchive& NoveltyArchive::operator=(NoveltyArchive&&) noexcept = default;

void NoveltyArchive::add(const double* d) {
  if (growable_ && size_ == capacity()) {
    points_.conservativeResize(Eigen::NoChange, 2 * capacity());
    next_ = size_;
  }
  points_.col(next_) = Eigen::Map<const Eigen::VectorXd>(d, dim());
  next_ = (next_ + 1) % capacity();
  size_ = std::min(size_ + 1, capacity());
  index_.reset();
}

Eigen::VectorXd NoveltyArchive::novelty(const Eigen::MatrixXd& queries, int k) {
  if (queries.rows() != dim()) throw std::invalid_argument("novelty: query dimension mismatch");
  const int n = static_cast<int>(queries.cols());
  Eigen::VectorXd out = Eigen::VectorXd::Zero(n);
  if (size_ == 0 || k < 1) return out;
  // A tree pays off for low-dimensional descriptors; beyond that, scan.
  if (dim() > 8) return novelty_brute_force(queries, k);
  if (!index_) index_ = std::make_unique<Index>(&points_, static_cast<size_t>(size_), dim());
  const size_t kk = static_cast<size_t>(std::min(k, size_));
  std::vector<size_t> idx(kk);
  std::vector<double> dist2(kk);
  for (int j = 0; j < n; ++j) {
    const size_t found = index_->tree.knnSearch(queries.col(j).data(), kk, idx.data(), dist2.data());
    double sum = 0;
    for (size_t i = 0; i < found; ++i) sum += std::sqrt(dist2[i]);
    out[j] = found > 0 ? sum / static_cast<double>(found) : 0.0;
  }
  return out;
}

Eigen::VectorXd NoveltyArchive::novelty_brute_force(const Eigen::MatrixXd& queries, int k) const {
  const int n = static_cast<int>(queries.cols());
  Eigen::VectorXd out = Eigen::VectorXd::Zero(n);
  if (size_ == 0 || k < 1) return out;
  const int kk = std::min(k, size_);
  std::vector<double> d(size_);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < size_; ++i) d[i] = (points_.col(i) - queries.col(j)).norm();
    std::partial_sort(d.begin(), d.begin() + kk, d.end());
    double sum = 0;
    for (int i = 0; i < kk; ++i) sum += d[i];
    out[j] = sum / kk;
  }
  return out;
}

void NoveltyArchive::save(checkpoint::NoveltyState* state) const {
  state->set_dim(static_cast<uint32_t>(dim()));
  state->set_capacity(static_cast<uint32_t>(capacity()));
  state->set_growable(growable_);
  state->set_size(static_cast<uint32_t>(size_));
  state->set_next(static_cast<uint32_t>(next_));
  state->mutable_points()->Add(points_.data(), points_.data() + static_cast<size_t>(size_) * dim());
}

void NoveltyArchive::load(const checkpoint::NoveltyState& state) {
  const int64_t d = state.dim(), cap = state.capacity(), n = state.size();
  if (d != dim() || cap < 1 || n > cap || state.next() >= cap || state.points_size() != n * d ||
      state.growable() != growable_ || (!growable_ && cap != capacity()) || cap > (1LL << 30))
    throw ConfigError("checkpoint: novelty archive state does not match the config");
  points_ = Eigen::MatrixXd::Zero(d, cap);
  if (n > 0) points_.leftCols(n) = Eigen::Map<const Eigen::MatrixXd>(state.points().data(), d, n);
  size_ = static_cast<int>(n);
  next_ = static_cast<int>(state.next());
  index_.reset();
}

}  // namespace qdfleet
