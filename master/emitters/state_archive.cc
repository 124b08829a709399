#include "master/emitters/state_archive.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <nanoflann.hpp>
#include <stdexcept>
#include <vector>

namespace qdfleet {

namespace {
// Beyond this many dimensions a tree no longer beats a scan.
constexpr int kMaxTreeDim = 8;
}  // namespace

struct StateArchive::Index {
  // nanoflann's dataset interface over the held descriptors.
  struct Dataset {
    const Eigen::MatrixXf* points;
    size_t kdtree_get_point_count() const { return static_cast<size_t>(points->cols()); }
    float kdtree_get_pt(size_t i, size_t d) const {
      return (*points)(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(i));
    }
    template <class Box>
    bool kdtree_get_bbox(Box&) const { return false; }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Dataset>, Dataset, -1, size_t>;
  Dataset data;
  Tree tree;
  Index(const Eigen::MatrixXf* points, int dim)
      : data{points}, tree(dim, data, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    tree.buildIndex();
  }
};

StateArchive::StateArchive(int dim, StateArchiveSettings settings) : dim_(dim), settings_(settings) {
  if (dim < 1 || settings.max_size < 1 || settings.neighbours < 1)
    throw std::invalid_argument("state archive: dimension, size and neighbours must be at least 1");
  data_.resize(dim, 0);
}

StateArchive::~StateArchive() = default;

StateArchive::StateArchive(const StateArchive& o)
    : dim_(o.dim_), settings_(o.settings_), size_(o.size_), kept_(o.kept_), data_(o.data_) {
  rebuild_index();
}

StateArchive& StateArchive::operator=(const StateArchive& o) {
  if (this == &o) return *this;
  dim_ = o.dim_;
  settings_ = o.settings_;
  size_ = o.size_;
  kept_ = o.kept_;
  data_ = o.data_;
  rebuild_index();
  return *this;
}

void StateArchive::rebuild_index() {
  index_.reset();
  if (size_ > 0 && dim_ <= kMaxTreeDim) index_ = std::make_unique<Index>(&data_, dim_);
}

float StateArchive::nearest_held_squared(const float* x) const {
  if (!index_) return nearest_squared(data_, size_, x);
  size_t i = 0;
  float d2 = 0;
  return index_->tree.knnSearch(x, 1, &i, &d2) == 1 ? d2 : std::numeric_limits<float>::infinity();
}

float StateArchive::nearest_squared(const Eigen::MatrixXf& points, int64_t count, const float* x) const {
  if (count == 0) return std::numeric_limits<float>::infinity();
  const Eigen::Map<const Eigen::VectorXf> v(x, dim_);
  return (points.leftCols(count).colwise() - v).colwise().squaredNorm().minCoeff();
}

void StateArchive::insert(const Eigen::MatrixXf& states) { insert_with(states, true); }
void StateArchive::insert_brute_force(const Eigen::MatrixXf& states) { insert_with(states, false); }

void StateArchive::insert_with(const Eigen::MatrixXf& states, bool tree) {
  if (states.rows() != dim_) throw std::invalid_argument("state archive: descriptors of the wrong size");
  const int64_t n = states.cols();
  const float threshold = static_cast<float>(settings_.acceptance_threshold);
  const float t2 = threshold * threshold;
  // Both tests against the archive as it was before the batch, as QDax does.
  std::vector<uint8_t> far(static_cast<size_t>(n));
  for (int64_t j = 0; j < n; ++j) {
    const float* x = states.col(j).data();
    far[j] = (tree ? nearest_held_squared(x) : nearest_squared(data_, size_, x)) > t2;
  }
  Eigen::MatrixXf batch(dim_, n);  // the batch's kept descriptors
  int64_t in_batch = 0;
  for (int64_t j = 0; j < n; ++j) {
    if (!far[j] || nearest_squared(batch, in_batch, states.col(j).data()) <= t2) continue;
    batch.col(in_batch++) = states.col(j);
    const int64_t slot = kept_ % settings_.max_size;
    if (slot >= size_) {
      data_.conservativeResize(Eigen::NoChange, slot + 1);
      size_ = slot + 1;
    }
    data_.col(slot) = states.col(j);
    ++kept_;
  }
  rebuild_index();
}

Eigen::VectorXf StateArchive::novelty(const Eigen::MatrixXf& states) const {
  if (!index_) return novelty_brute_force(states);
  if (states.rows() != dim_) throw std::invalid_argument("state archive: descriptors of the wrong size");
  Eigen::VectorXf out(states.cols());
  const size_t k = static_cast<size_t>(std::min<int64_t>(settings_.neighbours, size_));
  std::vector<size_t> idx(k);
  std::vector<float> d2(k);
  for (Eigen::Index j = 0; j < states.cols(); ++j) {
    const size_t found = index_->tree.knnSearch(states.col(j).data(), k, idx.data(), d2.data());
    double sum = 0;
    for (size_t i = 0; i < found; ++i) sum += d2[i];  // nearest first
    out[j] = static_cast<float>(settings_.scaling_ratio * sum / static_cast<double>(found));
  }
  return out;
}

Eigen::VectorXf StateArchive::novelty_brute_force(const Eigen::MatrixXf& states) const {
  if (states.rows() != dim_) throw std::invalid_argument("state archive: descriptors of the wrong size");
  Eigen::VectorXf out = Eigen::VectorXf::Zero(states.cols());
  if (size_ == 0) return out;
  const int64_t k = std::min<int64_t>(settings_.neighbours, size_);
  std::vector<float> d(static_cast<size_t>(size_));
  for (int64_t j = 0; j < states.cols(); ++j) {
    const Eigen::VectorXf v = states.col(j);
    Eigen::Map<Eigen::RowVectorXf>(d.data(), size_) = (data_.colwise() - v).colwise().squaredNorm();
    std::partial_sort(d.begin(), d.begin() + k, d.end());
    double sum = 0;
    for (int64_t i = 0; i < k; ++i) sum += d[i];  // nearest first
    out[j] = static_cast<float>(settings_.scaling_ratio * sum / static_cast<double>(k));
  }
  return out;
}

namespace {
constexpr char kMagic[8] = {'q', 'd', 's', 't', 'a', 'r', '1', '\0'};
}

std::string StateArchive::save() const {
  std::string out(kMagic, sizeof(kMagic));
  const int64_t header[4] = {dim_, settings_.max_size, size_, kept_};
  out.append(reinterpret_cast<const char*>(header), sizeof(header));
  out.append(reinterpret_cast<const char*>(data_.data()), sizeof(float) * static_cast<size_t>(data_.size()));
  return out;
}

void StateArchive::load(const std::string& bytes) {
  int64_t header[4];
  if (bytes.size() < sizeof(kMagic) + sizeof(header) || bytes.compare(0, sizeof(kMagic), kMagic, sizeof(kMagic)) != 0)
    throw std::runtime_error("state archive: not a saved archive");
  std::memcpy(header, bytes.data() + sizeof(kMagic), sizeof(header));
  if (header[0] != dim_ || header[1] != settings_.max_size)
    throw std::runtime_error("state archive: saved with another dimension or size");
  const int64_t size = header[2], kept = header[3];
  if (size < 0 || size > settings_.max_size || kept < size || (kept < settings_.max_size && kept != size))
    throw std::runtime_error("state archive: inconsistent counters");
  const size_t floats = static_cast<size_t>(size) * dim_;
  if (bytes.size() != sizeof(kMagic) + sizeof(header) + floats * sizeof(float))
    throw std::runtime_error("state archive: wrong length");
  data_.resize(dim_, size);
  std::memcpy(data_.data(), bytes.data() + sizeof(kMagic) + sizeof(header), floats * sizeof(float));
  size_ = size;
  kept_ = kept;
  rebuild_index();
}

}  // namespace qdfleet
