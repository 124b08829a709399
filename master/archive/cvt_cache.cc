#include "master/archive/cvt_cache.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "common/durable_file.h"
#include "common/sha256.h"

namespace qdfleet {

namespace {

// Bumped whenever the k-means or its draws change what centroids given inputs produce, so
// that no file of an older version is ever read as this one's.
constexpr const char* kVersion = "qdfleet cvt centroids v1";

std::string exact(double v) {
  char text[40];
  std::snprintf(text, sizeof text, "%a", v);
  return text;
}

// Every input that determines the centroids, written exactly (hex floats).
std::string inputs_text(int cells, int samples, int max_iterations, const Eigen::VectorXd& lower,
                        const Eigen::VectorXd& upper, uint64_t key) {
  std::ostringstream s;
  s << kVersion << " cells=" << cells << " samples=" << samples << " max_iterations=" << max_iterations
    << " key=" << key << " lower=";
  for (int k = 0; k < lower.size(); ++k) s << (k ? "," : "") << exact(lower[k]);
  s << " upper=";
  for (int k = 0; k < upper.size(); ++k) s << (k ? "," : "") << exact(upper[k]);
  return s.str();
}

// The file: the inputs line, the centroids' raw doubles (dim x cells, column-major), and the
// SHA-256 of both.
std::string encode(const std::string& inputs, const Eigen::MatrixXd& centroids) {
  std::string bytes = inputs + "\n";
  bytes.append(reinterpret_cast<const char*>(centroids.data()), sizeof(double) * centroids.size());
  const Sha256 digest = sha256(bytes);
  bytes.append(reinterpret_cast<const char*>(digest.data()), digest.size());
  return bytes;
}

// The centroids the file holds for `inputs`, or an empty matrix with `why` set.
Eigen::MatrixXd decode(const std::string& bytes, const std::string& inputs, int dim, int cells, std::string* why) {
  const size_t header = inputs.size() + 1, body = sizeof(double) * static_cast<size_t>(dim) * cells;
  if (bytes.size() != header + body + 32) {
    *why = "it has " + std::to_string(bytes.size()) + " bytes, not " + std::to_string(header + body + 32);
    return {};
  }
  if (bytes.compare(0, header, inputs + "\n") != 0) {
    *why = "it holds the centroids of other inputs";
    return {};
  }
  const Sha256 digest = sha256(bytes.data(), header + body);
  if (std::memcmp(digest.data(), bytes.data() + header + body, digest.size()) != 0) {
    *why = "its checksum does not match its contents";
    return {};
  }
  Eigen::MatrixXd centroids(dim, cells);
  std::memcpy(centroids.data(), bytes.data() + header, body);
  if (!centroids.allFinite()) {
    *why = "it holds non-finite centroids";
    return {};
  }
  return centroids;
}

}  // namespace

CvtCacheResult cached_cvt(const std::string& dir, int cells, int samples, int max_iterations,
                          const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, uint64_t key,
                          const CvtLocator::Progress& progress) {
  const std::string inputs = inputs_text(cells, samples, max_iterations, lower, upper, key);
  CvtCacheResult r;
  r.file = (std::filesystem::path(dir) / ("cvt-" + hex(sha256(inputs), 16) + ".bin")).string();
  std::ifstream in(r.file, std::ios::binary);
  if (in) {
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::string why;
    Eigen::MatrixXd centroids = decode(bytes, inputs, static_cast<int>(lower.size()), cells, &why);
    if (centroids.size() > 0) {
      r.locator = std::make_shared<CvtLocator>(std::move(centroids));
      r.loaded = true;
      return r;
    }
    r.warning = "CVT cache " + r.file + " not used: " + why + "; computing the centroids again";
  }
  r.locator = std::make_shared<CvtLocator>(cells, samples, max_iterations, lower, upper, key, progress);
  try {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw OutputError("cannot create " + dir + ": " + ec.message());
    write_file_atomically(r.file, encode(inputs, r.locator->centroids()));
  } catch (const OutputError& e) {
    r.warning += (r.warning.empty() ? "" : "; ") + std::string("CVT cache not written: ") + e.what();
  }
  return r;
}

}  // namespace qdfleet
