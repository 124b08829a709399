#include "master/learning/state_archive.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

namespace qdfleet {

StateArchive::StateArchive(int dim, StateArchiveSettings settings) : dim_(dim), settings_(settings) {
  if (dim < 1 || settings.max_size < 1 || settings.neighbours < 1)
    throw std::invalid_argument("state archive: dimension, size and neighbours must be at least 1");
  data_.resize(dim, 0);
}

float StateArchive::nearest_squared(const Eigen::MatrixXf& points, int64_t count, const float* x) const {
  if (count == 0) return std::numeric_limits<float>::infinity();
  const Eigen::Map<const Eigen::VectorXf> v(x, dim_);
  return (points.leftCols(count).colwise() - v).colwise().squaredNorm().minCoeff();
}

void StateArchive::insert(const Eigen::MatrixXf& states) {
  if (states.rows() != dim_) throw std::invalid_argument("state archive: descriptors of the wrong size");
  const int64_t n = states.cols();
  const float threshold = static_cast<float>(settings_.acceptance_threshold);
  const float t2 = threshold * threshold;
  // Both tests against the archive as it was before the batch, as QDax does.
  std::vector<uint8_t> far(static_cast<size_t>(n));
  for (int64_t j = 0; j < n; ++j) far[j] = nearest_squared(data_, size_, states.col(j).data()) > t2;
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
}

Eigen::VectorXf StateArchive::novelty(const Eigen::MatrixXf& states) const {
  if (states.rows() != dim_) throw std::invalid_argument("state archive: descriptors of the wrong size");
  Eigen::VectorXf out = Eigen::VectorXf::Zero(states.cols());
  if (size_ == 0) return out;
  const int64_t k = std::min<int64_t>(settings_.neighbours, size_);
  std::vector<float> d(static_cast<size_t>(size_));
  for (int64_t j = 0; j < states.cols(); ++j) {
    const Eigen::VectorXf v = states.col(j);
    Eigen::Map<Eigen::RowVectorXf>(d.data(), size_) = (data_.colwise() - v).colwise().squaredNorm();
    std::nth_element(d.begin(), d.begin() + (k - 1), d.end());
    double sum = 0;
    for (int64_t i = 0; i < k; ++i) sum += d[i];  // the k smallest, in any order: summed in double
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
}

}  // namespace qdfleet
